"""Vectorised kinematics over whole trajectories: forward kinematics, CoM, and the closed-form leg IK.

Every function here works on a batch of n configurations at once (n = number of control ticks), with numpy
only, so a 600-tick trajectory costs a few hundred microseconds instead of 600 Python-level Pinocchio calls.
The forward kinematics reads joint placements, axes and inertias from the Pinocchio model, and is checked
against ``pinocchio.forwardKinematics`` / ``centerOfMass`` in ``tests/robot/test_kinematics.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import pinocchio as pin

from pipeline.robot.leg_numeric import KNEE, leg_ik_numeric_into, numeric_scratch
from pipeline.robot.model import LegGeometry


def rot_x(angle: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations about x by ``angle`` (n,) rad."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(angle) + (3, 3))
    out[..., 0, 0] = 1.0
    out[..., 1, 1], out[..., 1, 2] = c, -s
    out[..., 2, 1], out[..., 2, 2] = s, c
    return out


def rot_y(angle: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations about y by ``angle`` (n,) rad."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(angle) + (3, 3))
    out[..., 1, 1] = 1.0
    out[..., 0, 0], out[..., 0, 2] = c, s
    out[..., 2, 0], out[..., 2, 2] = -s, c
    return out


def rot_z(angle: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations about z by ``angle`` (n,) rad."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(angle) + (3, 3))
    out[..., 2, 2] = 1.0
    out[..., 0, 0], out[..., 0, 1] = c, -s
    out[..., 1, 0], out[..., 1, 1] = s, c
    return out


def quat_to_rot(quat_xyzw: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotation matrices from (n, 4) unit quaternions in Pinocchio's (x, y, z, w) order."""
    quat = np.asarray(quat_xyzw, dtype=np.float64)
    if quat.ndim == 2 and quat.shape[1] == 4:
        return _quat_to_rot(quat)  # compiled: a trajectory's base rotations in microseconds, not 0.1 ms
    x, y, z, w = np.moveaxis(quat, -1, 0)
    out = np.empty(x.shape + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - z * w)
    out[..., 0, 2] = 2 * (x * z + y * w)
    out[..., 1, 0] = 2 * (x * y + z * w)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - x * w)
    out[..., 2, 0] = 2 * (x * z - y * w)
    out[..., 2, 1] = 2 * (y * z + x * w)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


@numba.njit(cache=True)
def _quat_to_rot(quat):  # pragma: no cover - compiled
    """The same expressions as :func:`quat_to_rot`'s numpy path, tick by tick (bit for bit the same)."""
    n = quat.shape[0]
    out = np.empty((n, 3, 3))
    for k in range(n):
        x, y, z, w = quat[k, 0], quat[k, 1], quat[k, 2], quat[k, 3]
        out[k, 0, 0] = 1 - 2 * (y * y + z * z)
        out[k, 0, 1] = 2 * (x * y - z * w)
        out[k, 0, 2] = 2 * (x * z + y * w)
        out[k, 1, 0] = 2 * (x * y + z * w)
        out[k, 1, 1] = 1 - 2 * (x * x + z * z)
        out[k, 1, 2] = 2 * (y * z - x * w)
        out[k, 2, 0] = 2 * (x * z - y * w)
        out[k, 2, 1] = 2 * (y * z + x * w)
        out[k, 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def rotation_angle(rot: np.ndarray) -> np.ndarray:
    """(n,) angle in rad of the rotations (n, 3, 3) (0 for the identity).

    Uses atan2(|axis part|, cos part), accurate near 0 where arccos((tr - 1) / 2) bottoms out at ~1e-8 rad.
    """
    cos = 0.5 * (np.trace(rot, axis1=-2, axis2=-1) - 1.0)
    vee = np.stack([rot[..., 2, 1] - rot[..., 1, 2], rot[..., 0, 2] - rot[..., 2, 0],
                    rot[..., 1, 0] - rot[..., 0, 1]], -1)
    return np.arctan2(0.5 * np.linalg.norm(vee, axis=-1), cos)


@dataclass(frozen=True)
class BatchKinematics:
    """Joint placements of a batch of configurations in the world frame.

    ``rotation`` is (n, njoints, 3, 3), ``translation`` (n, njoints, 3) in m; index 0 is the universe.
    """

    rotation: np.ndarray
    translation: np.ndarray


_KIND_CODE = {"JointModelFreeFlyer": 1, "JointModelRX": 2, "JointModelRY": 3, "JointModelRZ": 4}
_MODEL_ARRAYS: dict[tuple[int, str], tuple] = {}


def cached_model_arrays(model: pin.Model, name: str, build) -> tuple:
    """``build(model)``, computed once per (model, name): arrays read from a Pinocchio model for compiled kernels."""
    key = (id(model), name)
    hit = _MODEL_ARRAYS.get(key)
    if hit is not None and hit[0] is model:
        return hit[1]
    arrays = build(model)
    _MODEL_ARRAYS[key] = (model, arrays)
    return arrays


def chain_arrays(model: pin.Model) -> tuple:
    """Joint kinds, parents, q indices, v indices and fixed placements (rotations, translations) of ``model``."""
    return cached_model_arrays(model, "chain", _build_chain_arrays)


def _build_chain_arrays(model: pin.Model) -> tuple:
    kinds = np.zeros(model.njoints, dtype=np.int64)
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        if kind not in _KIND_CODE:
            raise ValueError(f"forward_kinematics: unsupported joint type {kind}")
        kinds[j] = _KIND_CODE[kind]
    return (
        kinds,
        np.array(model.parents, dtype=np.int64),
        np.array([max(model.joints[j].idx_q, 0) for j in range(model.njoints)], dtype=np.int64),
        np.array([max(model.joints[j].idx_v, 0) for j in range(model.njoints)], dtype=np.int64),
        np.array([model.jointPlacements[j].rotation for j in range(model.njoints)]),
        np.array([model.jointPlacements[j].translation for j in range(model.njoints)]),
    )


def identity_arrays(model: pin.Model) -> np.ndarray:
    """(njoints,) bool: the joint placements of ``model`` with the identity rotation (:func:`identity_placements`)."""
    return cached_model_arrays(model, "identity", lambda m: identity_placements(chain_arrays(m)[4]))


def inertia_arrays(model: pin.Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(njoints,) body masses, kg; (njoints, 3) CoM levers, m, and (njoints, 3, 3) rotational inertias about the
    CoM, kg m^2, all in the joint frames."""
    return cached_model_arrays(model, "inertia", lambda m: (
        np.array([i.mass for i in m.inertias]), np.array([i.lever for i in m.inertias]),
        np.array([i.inertia for i in m.inertias])))


def forward_kinematics(model: pin.Model, q: np.ndarray) -> BatchKinematics:
    """World placement of every joint for the configurations ``q`` (n, nq) of a free-flyer + revolute model."""
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=np.float64)
    kinds, parents, idx_q, _, place_rot, place_pos = chain_arrays(model)
    rot, pos = _forward_kinematics(q, kinds, parents, idx_q, place_rot, place_pos, identity_arrays(model))
    return BatchKinematics(rot, pos)


@numba.njit(cache=True)
def _forward_kinematics(q, kinds, parents, idx_q, place_rot, place_pos, identity):  # pragma: no cover - compiled
    n, nj = q.shape[0], kinds.size
    rot = np.empty((n, nj, 3, 3))
    pos = np.empty((n, nj, 3))
    cs = np.empty((n, q.shape[1], 2))
    for k in range(n):
        for i in range(q.shape[1]):
            cs[k, i, 0] = np.cos(q[k, i])
            cs[k, i, 1] = np.sin(q[k, i])
    _forward_kinematics_into(q, cs, kinds, parents, idx_q, place_rot, place_pos, identity, rot, pos, np.int64(0), n)
    return rot, pos


@numba.njit(cache=True)
def identity_placements(place_rot):  # pragma: no cover - compiled
    """(nj,) bool: which joint placements (nj, 3, 3) have the identity rotation (their products are skipped)."""
    nj = place_rot.shape[0]
    identity = np.ones(nj, dtype=np.bool_)
    for j in range(nj):
        for a in range(3):
            for b in range(3):
                if place_rot[j, a, b] != (1.0 if a == b else 0.0):
                    identity[j] = False
    return identity


@numba.njit(cache=True)
def _forward_kinematics_into(q, cs, kinds, parents, idx_q, place_rot, place_pos, identity, rot, pos, first,
                             stop):  # pragma: no cover - compiled
    """FK into (n, nj, 3, 3), (n, nj, 3) at the ticks first <= k < stop (the others keep their values); revolute
    joint i turns by the angle whose (cos, sin) is cs[k, i]; ``identity``: the placements with the identity rotation
    (:func:`identity_placements`).

    Products with the zeros and ones of identity placements and of single-axis rotations are skipped: the result
    is the general product's to the bit (x * 1 + y * 0 + z * 0 = x), at about a third of the multiplications.
    """
    nj = kinds.size
    for k in range(first, stop):
        for a in range(3):
            pos[k, 0, a] = 0.0
            for b in range(3):
                rot[k, 0, a, b] = 1.0 if a == b else 0.0
        for j in range(1, nj):
            p = parents[j]
            # F = R_parent @ R_placement ; pos_j = p_parent + R_parent @ t_placement
            r00, r01, r02 = rot[k, p, 0, 0], rot[k, p, 0, 1], rot[k, p, 0, 2]
            r10, r11, r12 = rot[k, p, 1, 0], rot[k, p, 1, 1], rot[k, p, 1, 2]
            r20, r21, r22 = rot[k, p, 2, 0], rot[k, p, 2, 1], rot[k, p, 2, 2]
            t0, t1, t2 = place_pos[j, 0], place_pos[j, 1], place_pos[j, 2]
            px = pos[k, p, 0] + r00 * t0 + r01 * t1 + r02 * t2
            py = pos[k, p, 1] + r10 * t0 + r11 * t1 + r12 * t2
            pz = pos[k, p, 2] + r20 * t0 + r21 * t1 + r22 * t2
            if identity[j]:
                f00, f01, f02, f10, f11, f12, f20, f21, f22 = r00, r01, r02, r10, r11, r12, r20, r21, r22
            else:
                g = place_rot[j]
                f00 = r00 * g[0, 0] + r01 * g[1, 0] + r02 * g[2, 0]
                f01 = r00 * g[0, 1] + r01 * g[1, 1] + r02 * g[2, 1]
                f02 = r00 * g[0, 2] + r01 * g[1, 2] + r02 * g[2, 2]
                f10 = r10 * g[0, 0] + r11 * g[1, 0] + r12 * g[2, 0]
                f11 = r10 * g[0, 1] + r11 * g[1, 1] + r12 * g[2, 1]
                f12 = r10 * g[0, 2] + r11 * g[1, 2] + r12 * g[2, 2]
                f20 = r20 * g[0, 0] + r21 * g[1, 0] + r22 * g[2, 0]
                f21 = r20 * g[0, 1] + r21 * g[1, 1] + r22 * g[2, 1]
                f22 = r20 * g[0, 2] + r21 * g[1, 2] + r22 * g[2, 2]
            i = idx_q[j]
            kind = kinds[j]
            if kind == 1:
                x, y, z, w = q[k, i + 3], q[k, i + 4], q[k, i + 5], q[k, i + 6]
                l00 = 1 - 2 * (y * y + z * z)
                l01 = 2 * (x * y - z * w)
                l02 = 2 * (x * z + y * w)
                l10 = 2 * (x * y + z * w)
                l11 = 1 - 2 * (x * x + z * z)
                l12 = 2 * (y * z - x * w)
                l20 = 2 * (x * z - y * w)
                l21 = 2 * (y * z + x * w)
                l22 = 1 - 2 * (x * x + y * y)
                px += f00 * q[k, i] + f01 * q[k, i + 1] + f02 * q[k, i + 2]
                py += f10 * q[k, i] + f11 * q[k, i + 1] + f12 * q[k, i + 2]
                pz += f20 * q[k, i] + f21 * q[k, i + 1] + f22 * q[k, i + 2]
                g00 = f00 * l00 + f01 * l10 + f02 * l20
                g01 = f00 * l01 + f01 * l11 + f02 * l21
                g02 = f00 * l02 + f01 * l12 + f02 * l22
                g10 = f10 * l00 + f11 * l10 + f12 * l20
                g11 = f10 * l01 + f11 * l11 + f12 * l21
                g12 = f10 * l02 + f11 * l12 + f12 * l22
                g20 = f20 * l00 + f21 * l10 + f22 * l20
                g21 = f20 * l01 + f21 * l11 + f22 * l21
                g22 = f20 * l02 + f21 * l12 + f22 * l22
            else:
                c, s = cs[k, i, 0], cs[k, i, 1]
                if kind == 2:  # Rx: columns (f0, c f1 + s f2, -s f1 + c f2)
                    g00, g01, g02 = f00, f01 * c + f02 * s, f01 * -s + f02 * c
                    g10, g11, g12 = f10, f11 * c + f12 * s, f11 * -s + f12 * c
                    g20, g21, g22 = f20, f21 * c + f22 * s, f21 * -s + f22 * c
                elif kind == 3:  # Ry: columns (c f0 - s f2, f1, s f0 + c f2)
                    g00, g01, g02 = f00 * c + f02 * -s, f01, f00 * s + f02 * c
                    g10, g11, g12 = f10 * c + f12 * -s, f11, f10 * s + f12 * c
                    g20, g21, g22 = f20 * c + f22 * -s, f21, f20 * s + f22 * c
                else:  # Rz: columns (c f0 + s f1, -s f0 + c f1, f2)
                    g00, g01, g02 = f00 * c + f01 * s, f00 * -s + f01 * c, f02
                    g10, g11, g12 = f10 * c + f11 * s, f10 * -s + f11 * c, f12
                    g20, g21, g22 = f20 * c + f21 * s, f20 * -s + f21 * c, f22
            pos[k, j, 0], pos[k, j, 1], pos[k, j, 2] = px, py, pz
            rot[k, j, 0, 0], rot[k, j, 0, 1], rot[k, j, 0, 2] = g00, g01, g02
            rot[k, j, 1, 0], rot[k, j, 1, 1], rot[k, j, 1, 2] = g10, g11, g12
            rot[k, j, 2, 0], rot[k, j, 2, 1], rot[k, j, 2, 2] = g20, g21, g22


def center_of_mass(model: pin.Model, kin: BatchKinematics) -> np.ndarray:
    """(n, 3) whole-body CoM, m, from batched joint placements."""
    masses, levers, _ = inertia_arrays(model)
    out = np.empty((kin.rotation.shape[0], 3))
    n = out.shape[0]
    _center_of_mass_into(kin.rotation, kin.translation, masses, levers, out, 0, n)
    return out


@numba.njit(cache=True)
def _center_of_mass_into(rot, pos, masses, levers, out, first, stop):  # pragma: no cover - compiled
    """(n, 3) CoM into ``out`` at the ticks first <= k < stop."""
    nj = rot.shape[1]
    total = 0.0
    for j in range(nj):
        total += masses[j]
    for k in range(first, stop):
        for a in range(3):
            out[k, a] = 0.0
        for j in range(nj):
            for a in range(3):
                v = pos[k, j, a]
                for b in range(3):
                    v += rot[k, j, a, b] * levers[j, b]
                out[k, a] += masses[j] * v
        for a in range(3):
            out[k, a] /= total
    return out


def frame_placement(model: pin.Model, kin: BatchKinematics, frame_id: int) -> tuple[np.ndarray, np.ndarray]:
    """World rotation (n, 3, 3) and position (n, 3), m, of frame ``frame_id``."""
    frame = model.frames[frame_id]
    r_joint, p_joint = kin.rotation[:, frame.parentJoint], kin.translation[:, frame.parentJoint]
    return r_joint @ frame.placement.rotation, p_joint + r_joint @ frame.placement.translation


def frame_errors(model: pin.Model, kin: BatchKinematics, frame_id: int, target: np.ndarray,
                 target_rotation: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World position (n, 3), m, of frame ``frame_id``, its distance (n,) to ``target`` (n, 3), m, and its rotation
    angle (n,) from ``target_rotation`` (n, 3, 3), rad (None: from the world axes, flat targets):
    :func:`frame_placement` and :func:`rotation_angle` fused."""
    frame = model.frames[frame_id]
    rot = kin.rotation
    position, distance, angle = _frame_errors(rot, kin.translation, frame.parentJoint,
                                              np.asarray(frame.placement.rotation),
                                              np.asarray(frame.placement.translation),
                                              np.ascontiguousarray(target, dtype=np.float64))
    if target_rotation is not None:
        frame_rot = rot[:, frame.parentJoint] @ np.asarray(frame.placement.rotation)
        angle = rotation_angle(np.swapaxes(target_rotation, 1, 2) @ frame_rot)
    return position, distance, angle


@numba.njit(cache=True)
def _frame_errors(rot, pos, joint, frame_rot, frame_pos, target):  # pragma: no cover - compiled
    n = rot.shape[0]
    position = np.empty((n, 3))
    distance = np.empty(n)
    angle = np.empty(n)
    r = np.empty((3, 3))
    for k in range(n):
        sq = 0.0
        for a in range(3):
            v = pos[k, joint, a]
            for b in range(3):
                v += rot[k, joint, a, b] * frame_pos[b]
                r[a, b] = rot[k, joint, a, 0] * frame_rot[0, b] + rot[k, joint, a, 1] * frame_rot[1, b] \
                    + rot[k, joint, a, 2] * frame_rot[2, b]
            position[k, a] = v
            sq += (v - target[k, a]) ** 2
        distance[k] = np.sqrt(sq)
        cos = 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)
        vx, vy, vz = r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]
        angle[k] = np.arctan2(0.5 * np.sqrt(vx * vx + vy * vy + vz * vz), cos)
    return position, distance, angle


def leg_ik(
    leg: LegGeometry,
    base_position: np.ndarray,
    base_rotation: np.ndarray,
    sole_position: np.ndarray,
    sole_rotation: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form inverse kinematics of one hip-yaw/roll/pitch, knee, ankle-pitch/roll leg, vectorised.

    Args:
        leg: leg geometry (hip centre in the base frame, thigh and shank lengths, ankle-to-sole offset).
        base_position: (n, 3) base (waist) positions, m.
        base_rotation: (n, 3, 3) base orientations.
        sole_position: (n, 3) target sole positions, m.
        sole_rotation: (n, 3, 3) target sole orientations.

    Returns:
        joints: (n, 6) leg joint angles, rad (knee >= 0).
        overreach: (n,) how far, m, the hip-ankle distance lies outside [|thigh - shank|, thigh + shank];
            0 when the placement is reachable. Where it is > 0 the knee is clamped (straight or folded) and
            the sole misses its target by about that distance.
    """
    f64 = np.float64
    n = np.shape(base_position)[0]
    cs, overreach = np.empty((n, 6, 2)), np.empty((n, 1))
    _leg_ik_into(np.ascontiguousarray(base_position, f64), np.ascontiguousarray(base_rotation, f64),
                 np.ascontiguousarray(sole_position, f64), np.ascontiguousarray(sole_rotation, f64),
                 np.ascontiguousarray(leg.hip, f64), float(leg.thigh), float(leg.shank), float(leg.ankle_to_sole),
                 np.arange(6), cs, 0, overreach, 0, n, closed_form_scratch())
    return np.arctan2(cs[..., 1], cs[..., 0]), overreach[:, 0]


@numba.njit(cache=True)
def _unit(c, s):  # pragma: no cover - compiled
    """(cos, sin) of atan2(s, c): (c, s) / |(c, s)|, and (1, 0) for atan2(0, 0) = 0."""
    h = np.sqrt(c * c + s * s)
    if h == 0.0:
        return 1.0, 0.0
    return c / h, s / h


def closed_form_scratch() -> tuple:
    """Work arrays of :func:`_leg_ik_into`, made once by the caller."""
    return np.empty(3), np.empty(3), np.empty(3), np.empty((3, 3)), np.empty((3, 3))


@numba.njit(cache=True)
def _leg_ik_into(base_pos, base_rot, sole_pos, sole_rot, hip_offset, a, b, ankle_to_sole, columns, cs, side,
                 overreach, first, stop, work):  # pragma: no cover - compiled
    """Leg IK at the ticks first <= k < stop, written as (cos, sin) of each joint angle into
    ``cs[:, columns]`` (the angle is atan2(sin, cos)) and the overreach into ``overreach[:, side]``.

    No trigonometric call: every angle of the closed form is an atan2 (or an arccos) of known quantities, so its
    cosine and sine are those quantities normalised, and sums of angles follow from the addition formulas. The
    forward kinematics then uses the same (cos, sin), which is why the gait's IK + CoM loop costs a few square roots
    per joint.
    """
    lo, hi = abs(a - b), a + b
    hip, d, r, w, m = work
    for k in range(first, stop):
        for i in range(3):
            v = base_pos[k, i]
            for j in range(3):
                v += base_rot[k, i, j] * hip_offset[j]
            hip[i] = v
        for i in range(3):
            d[i] = hip[i] - (sole_pos[k, i] + sole_rot[k, i, 2] * ankle_to_sole)
        # Hip centre seen from the ankle, in the sole frame.
        for i in range(3):
            r[i] = sole_rot[k, 0, i] * d[0] + sole_rot[k, 1, i] * d[1] + sole_rot[k, 2, i] * d[2]
        dist = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
        reach = min(max(dist, lo), hi)
        overreach[k, side] = abs(dist - reach)
        # knee = arccos(ck) in [0, pi]
        ck = min(max((reach * reach - a * a - b * b) / (2 * a * b), -1.0), 1.0)
        sk = np.sqrt(max(1.0 - ck * ck, 0.0))
        # ankle roll = atan2(r1, r2); beta = atan2(r0, |(r1, r2)|); gamma = atan2(-a sk, a ck + b)
        cr, sr = _unit(r[2], r[1])
        h12 = np.sqrt(r[1] * r[1] + r[2] * r[2])
        cb, sb = _unit(h12, r[0])
        cg, sg = _unit(a * ck + b, -a * sk)
        # ankle pitch = gamma - beta
        cp, sp = cg * cb + sg * sb, sg * cb - cg * sb
        # Hip rotation Rz(q1) Rx(q2) Ry(q3) = R_base^T R_sole Rx(-q6) Ry(-(q4 + q5)).
        for i in range(3):
            for j in range(3):
                w[i, j] = base_rot[k, 0, i] * sole_rot[k, 0, j] + base_rot[k, 1, i] * sole_rot[k, 1, j] \
                    + base_rot[k, 2, i] * sole_rot[k, 2, j]
        cx, sx = cr, -sr
        cy, sy = ck * cp - sk * sp, -(sk * cp + ck * sp)
        for i in range(3):
            # (w Rx)[i] = (w0, w1 c + w2 s, -w1 s + w2 c); then times Ry.
            x0, x1, x2 = w[i, 0], w[i, 1] * cx + w[i, 2] * sx, -w[i, 1] * sx + w[i, 2] * cx
            m[i, 0] = x0 * cy - x2 * sy
            m[i, 1] = x1
            m[i, 2] = x0 * sy + x2 * cy
        c0, s0 = _unit(m[1, 1], -m[0, 1])
        c1, s1 = _unit(np.sqrt(m[0, 1] * m[0, 1] + m[1, 1] * m[1, 1]), m[2, 1])
        c2, s2 = _unit(m[2, 2], -m[2, 0])
        cs[k, columns[0], 0], cs[k, columns[0], 1] = c0, s0
        cs[k, columns[1], 0], cs[k, columns[1], 1] = c1, s1
        cs[k, columns[2], 0], cs[k, columns[2], 1] = c2, s2
        cs[k, columns[3], 0], cs[k, columns[3], 1] = ck, sk
        cs[k, columns[4], 0], cs[k, columns[4], 1] = cp, sp
        cs[k, columns[5], 0], cs[k, columns[5], 1] = cr, sr


@dataclass
class LegsAndCom:
    """Both legs solved for given base and sole placements, with the joint placements and the whole-body CoM.

    Attributes: overreach (n, 2) m (left, right, as :func:`leg_ik`); kinematics the joint placements; com (n, 3)
    whole-body CoM, m. The configurations themselves come from :meth:`LegSolver.configurations`.
    """

    overreach: np.ndarray
    kinematics: BatchKinematics
    com: np.ndarray


class LegSolver:
    """IK of both legs (closed form, or numeric for legs outside it) and the CoM of the result, for whole
    trajectories, in one compiled call.

    The buffers of the joint placements are allocated once per trajectory length and reused by every call
    (``solve`` returns views of them: copy what must outlive the next call).
    """

    def __init__(self, model: pin.Model, left: LegGeometry, right: LegGeometry, q_template: np.ndarray):
        self.model = model
        self.chain = chain_arrays(model)
        self.masses, self.levers, _ = inertia_arrays(model)
        self.hips = np.array([left.hip, right.hip], dtype=np.float64)
        self.lengths = np.array([[leg.thigh, leg.shank, leg.ankle_to_sole] for leg in (left, right)])
        self.columns = np.array([left.q_index, right.q_index], dtype=np.int64)
        self.q_template = np.asarray(q_template, dtype=np.float64)
        legs = (left, right)
        self.numeric = np.array([not leg.closed_form for leg in legs])
        self.knee_sign = np.sign(self.q_template[self.columns[:, 3]])  # the knee keeps its reference side
        self.reference = np.ascontiguousarray(self.q_template[self.columns])  # (2, 6): numeric legs' second start
        self.chain = (*self.chain, *(np.ascontiguousarray(np.array([getattr(leg, f) for leg in legs]), dtype=t)
                                     for f, t in (("chain_rot", np.float64), ("chain_pos", np.float64),
                                                  ("axes", np.int64), ("tip_rot", np.float64),
                                                  ("tip_pos", np.float64))))
        self.identity = identity_arrays(model)
        self.work = (numeric_scratch(), closed_form_scratch())
        self._buffers: tuple | None = None

    def _allocate(self, n: int) -> None:
        """Buffers for n ticks, the legs' angles and (cos, sin) at the template's."""
        nj, nq = self.chain[0].size, self.q_template.size
        cs = np.empty((n, nq, 2))
        cs[..., 0], cs[..., 1] = np.cos(self.q_template), np.sin(self.q_template)  # joints outside the legs
        theta = np.repeat(self.q_template[self.columns][:, None, :], n, axis=1)  # (2, n, 6), writable
        self._buffers = (np.empty((n, nq)), cs, np.empty((n, 2)), np.empty((n, nj, 3, 3)), np.empty((n, nj, 3)),
                         theta, np.empty((n, 3)))

    def solve(self, base_position: np.ndarray, base_rotation: np.ndarray, left_sole: np.ndarray,
              left_rotation: np.ndarray, right_sole: np.ndarray, right_rotation: np.ndarray,
              base_quaternion: np.ndarray | None = None) -> LegsAndCom:
        """Legs for (n, 3) base positions, (n, 3, 3) base rotations and the sole targets (n, 3), (n, 3, 3), m.

        The base quaternion of q is ``base_quaternion`` (n, 4) (x, y, z, w), whose rotation must be
        ``base_rotation`` (:func:`quat_to_rot`), or None: the template's (an upright waist, ``base_rotation`` its
        identity); joints outside the legs keep the template's values.
        """
        n = base_position.shape[0]
        sequential = False
        if self._buffers is None or self._buffers[0].shape[0] != n:
            self._allocate(n)
            sequential = True  # numeric legs: each tick from the previous one; later calls from their own last
        q, cs, overreach, rot, pos, theta, com = self._buffers
        q[:] = self.q_template
        q[:, :3] = base_position
        if base_quaternion is not None:
            q[:, 3:7] = base_quaternion
        kinds, parents, idx_q, _, place_rot, place_pos, *legs = self.chain
        _legs_and_com(np.ascontiguousarray(base_position), np.ascontiguousarray(base_rotation),
                      np.ascontiguousarray(left_sole), np.ascontiguousarray(left_rotation),
                      np.ascontiguousarray(right_sole), np.ascontiguousarray(right_rotation), self.hips, self.lengths,
                      self.columns, q, cs, overreach, kinds, parents, idx_q, place_rot, place_pos, self.masses,
                      self.levers, rot, pos, self.numeric, *legs, theta, sequential, self.knee_sign, self.reference,
                      True, com, self.identity, 0, n, *self.work)
        return LegsAndCom(overreach, BatchKinematics(rot, pos), com.copy())

    def track_com(self, base_position: np.ndarray, base_rotation: np.ndarray, left_sole: np.ndarray,
                  left_rotation: np.ndarray, right_sole: np.ndarray, right_rotation: np.ndarray,
                  base_quaternion: np.ndarray | None, com_target: np.ndarray, base_com_jacobian_inverse: np.ndarray,
                  tolerance: float, max_iterations: int) -> tuple[LegsAndCom, np.ndarray, np.ndarray]:
        """Legs whose whole-body CoM follows ``com_target`` (n, 3), m, tick after tick (the CoM correction of
        :func:`pipeline.gait.walk.walk_step` done per tick in one compiled pass, for numeric legs).

        The arguments are :meth:`solve`'s; ``base_position`` is the first guess of the base, corrected at each tick
        by R H R^T (com_target - com), R the tick's base rotation and H (3, 3) the inverse CoM Jacobian in the base
        frame: ``base_com_jacobian_inverse`` (d base / d CoM at the reference posture), learnt along the walk by
        Broyden's update (:func:`_track_com`), until the CoM is within ``tolerance``, m, or after ``max_iterations``
        corrections of that tick. Returns the solution, the bases (n, 3), m, and the corrections made per tick
        (n,).
        """
        n = base_position.shape[0]
        self._allocate(n)  # tick 0 starts from the template's legs
        q, cs, overreach, rot, pos, theta, com = self._buffers
        q[:] = self.q_template
        if base_quaternion is not None:
            q[:, 3:7] = base_quaternion
        kinds, parents, idx_q, _, place_rot, place_pos, *legs = self.chain
        base, iterations = np.empty((n, 3)), np.empty(n, dtype=np.int64)
        _track_com(np.ascontiguousarray(base_position), np.ascontiguousarray(base_rotation),
                   np.ascontiguousarray(left_sole), np.ascontiguousarray(left_rotation),
                   np.ascontiguousarray(right_sole), np.ascontiguousarray(right_rotation), self.hips, self.lengths,
                   self.columns, q, cs, overreach, kinds, parents, idx_q, place_rot, place_pos, self.masses,
                   self.levers, rot, pos, self.numeric, *legs, theta, self.knee_sign, self.reference, com,
                   self.identity,
                   np.ascontiguousarray(com_target, dtype=np.float64),
                   np.ascontiguousarray(base_com_jacobian_inverse, dtype=np.float64), float(tolerance),
                   int(max_iterations), base, iterations, *self.work)
        return LegsAndCom(overreach, BatchKinematics(rot, pos), com.copy()), base, iterations

    def configurations(self) -> np.ndarray:
        """(n, nq) configurations of the last :meth:`solve`: leg angles atan2(sin, cos) of its joint (cos, sin)."""
        q, cs = self._buffers[0], self._buffers[1]
        cols = self.columns.ravel()
        q[:, cols] = np.arctan2(cs[:, cols, 1], cs[:, cols, 0])
        return q


@numba.njit(cache=True)
def _legs_and_com(base_pos, base_rot, left_pos, left_rot, right_pos, right_rot, hips, lengths, columns, q, cs,
                  overreach, kinds, parents, idx_q, place_rot, place_pos, masses, levers, rot, pos, numeric,
                  chain_rot, chain_pos, axes, tip_rot, tip_pos, theta, sequential, knee_sign, reference, retry, com,
                  identity, first, stop, numeric_work, closed_work):  # pragma: no cover - compiled
    for side in range(2):
        sole_pos = left_pos if side == 0 else right_pos
        sole_rot = left_rot if side == 0 else right_rot
        if numeric[side]:
            leg_ik_numeric_into(base_pos, base_rot, sole_pos, sole_rot, chain_rot[side], chain_pos[side],
                                axes[side], tip_rot[side], tip_pos[side], columns[side], theta[side], sequential,
                                knee_sign[side], reference[side], retry, cs, side, overreach, first, stop,
                                numeric_work)
        else:
            _leg_ik_into(base_pos, base_rot, sole_pos, sole_rot, hips[side], lengths[side, 0], lengths[side, 1],
                         lengths[side, 2], columns[side], cs, side, overreach, first, stop, closed_work)
    _forward_kinematics_into(q, cs, kinds, parents, idx_q, place_rot, place_pos, identity, rot, pos, first, stop)
    _center_of_mass_into(rot, pos, masses, levers, com, first, stop)


SECANT_MIN = 1e-9
"""m: a base step shorter than this does not update the CoM correction's Jacobian (its CoM change would be mostly
rounding)."""
UNREACHED_CORRECTIONS = 3
"""Corrections of a tick whose legs do not reach their soles at its first solve (the step is infeasible by reach):
enough to keep its CoM continuous with its neighbours' (measured within 1e-7 to 3e-5 m; without them the jump made
the finite-difference ZMP meaningless), not enough to spend the iteration cap on a pose that cannot be reached."""
SECANT_COSINE = 1e-3
"""Broyden's update is skipped when the step and the Jacobian's image of its CoM change are this close to
orthogonal (its denominator s^T H y would divide by almost nothing)."""


@numba.njit(cache=True)
def _track_com(base_init, base_rot, left_pos, left_rot, right_pos, right_rot, hips, lengths, columns, q, cs,
               overreach, kinds, parents, idx_q, place_rot, place_pos, masses, levers, rot, pos, numeric, chain_rot,
               chain_pos, axes, tip_rot, tip_pos, theta, knee_sign, reference, com, identity, com_plan, jac_inv,
               tolerance, max_iterations, base, iterations, numeric_work, closed_work):  # pragma: no cover - compiled
    """Legs and CoM tick after tick, each tick's base corrected until its CoM is within ``tolerance`` of
    ``com_plan[k]`` (or after ``max_iterations`` corrections): base += R_k H (R_k^T (com_plan - com)), R_k the base
    rotation of tick k and H (3, 3) the inverse CoM Jacobian in the base frame.

    Tick k starts from the base offset (from ``base_init[k]``) and the legs of ticks k - 1 and k - 2, extrapolated
    linearly (carried from tick k - 1 when either did not converge, and the knee never extrapolated across its bound),
    so a tick usually needs one or two corrections of micrometres. H starts as ``jac_inv`` (the reference posture's)
    and is learnt along the walk by Broyden's update from each correction's step and CoM change, from solves whose
    legs reach their soles only. A tick whose legs do not reach their soles at its first solve (which also tries
    again from a bent knee) is out of reach: it is corrected with ``jac_inv`` at most ``UNREACHED_CORRECTIONS``
    times, its legs following with a few descent steps. A tick reached at its first solve keeps the full treatment
    (every solve may try again, up to ``max_iterations`` corrections) even where a correction moves its soles out of
    reach for a while. A correction that leaves the CoM farther from the plan is halved, and H returns to
    ``jac_inv`` (also after a tick that did not converge). The bases into ``base`` (n, 3),
    the corrections per tick into ``iterations`` (n,).
    """
    n = base_init.shape[0]
    err, last_err, local, step, y, hy, sh = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3), \
        np.empty(3), np.empty(3)
    h = jac_inv.copy()
    converged = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        order = 2 if k > 1 and converged[k - 1] and converged[k - 2] else (1 if k > 0 else 0)
        for a in range(3):
            if order == 2:
                base[k, a] = base_init[k, a] + 2.0 * (base[k - 1, a] - base_init[k - 1, a]) \
                    - (base[k - 2, a] - base_init[k - 2, a])
            elif order == 1:
                base[k, a] = base_init[k, a] + base[k - 1, a] - base_init[k - 1, a]
            else:
                base[k, a] = base_init[k, a]
        if order > 0:
            for side in range(2):
                for j in range(6):
                    c = columns[side, j]
                    c1, s1 = cs[k - 1, c, 0], cs[k - 1, c, 1]
                    ahead = 2.0 * theta[side, k - 1, j] - theta[side, k - 2, j] if order == 2 else 0.0
                    if order == 2 and not (j == KNEE and knee_sign[side] * ahead <= 0.0):
                        # (cos, sin) as a unit complex number: z_k = z_{k-1}^2 conj(z_{k-2})
                        theta[side, k, j] = ahead
                        c2, s2 = cs[k - 2, c, 0], cs[k - 2, c, 1]
                        cc, ss = c1 * c1 - s1 * s1, 2.0 * c1 * s1
                        cs[k, c, 0], cs[k, c, 1] = cc * c2 + ss * s2, ss * c2 - cc * s2
                    else:
                        theta[side, k, j] = theta[side, k - 1, j]
                        cs[k, c, 0], cs[k, c, 1] = c1, s1
        r = base_rot[k]
        done = 0
        learn = first_reached = False
        last_sq = np.inf
        while True:
            for a in range(3):
                q[k, a] = base[k, a]
            retry = done == 0 or first_reached
            _legs_and_com(base, base_rot, left_pos, left_rot, right_pos, right_rot, hips, lengths, columns, q, cs,
                          overreach, kinds, parents, idx_q, place_rot, place_pos, masses, levers, rot, pos, numeric,
                          chain_rot, chain_pos, axes, tip_rot, tip_pos, theta, np.bool_(False), knee_sign, reference,
                          retry, com, identity, k, k + 1, numeric_work, closed_work)
            sq = 0.0
            for a in range(3):
                err[a] = com_plan[k, a] - com[k, a]
                sq += err[a] * err[a]
            for a in range(3):  # the error in the base frame
                local[a] = r[0, a] * err[0] + r[1, a] * err[1] + r[2, a] * err[2]
            reached = overreach[k, 0] == 0.0 and overreach[k, 1] == 0.0
            if done == 0:
                first_reached = reached
            limit = max_iterations if first_reached else min(max_iterations, UNREACHED_CORRECTIONS)
            if done > 0 and sq > last_sq and done < limit:  # the last correction made it worse: back to half of it,
                h[:] = jac_inv  # with the reference Jacobian from now on
                for a in range(3):
                    step[a] *= 0.5
                for a in range(3):
                    base[k, a] -= r[a, 0] * step[0] + r[a, 1] * step[1] + r[a, 2] * step[2]
                learn = False
                done += 1
                continue
            if learn and reached:  # Broyden: H y = s for the last step s and its CoM change y (base frame)
                ss = 0.0
                for a in range(3):
                    y[a] = last_err[a] - local[a]
                    ss += step[a] * step[a]
                denom = hh = 0.0
                for a in range(3):
                    hy[a] = h[a, 0] * y[0] + h[a, 1] * y[1] + h[a, 2] * y[2]
                    denom += step[a] * hy[a]
                    hh += hy[a] * hy[a]
                if ss > SECANT_MIN * SECANT_MIN and abs(denom) > SECANT_COSINE * np.sqrt(ss * hh):
                    for b in range(3):
                        sh[b] = step[0] * h[0, b] + step[1] * h[1, b] + step[2] * h[2, b]
                    for a in range(3):
                        for b in range(3):
                            h[a, b] += (step[a] - hy[a]) * sh[b] / denom
            if np.sqrt(sq) <= tolerance:
                converged[k] = True
                break
            if done >= limit:
                break
            gain = h if reached else jac_inv
            last_sq = sq
            for a in range(3):
                step[a] = gain[a, 0] * local[0] + gain[a, 1] * local[1] + gain[a, 2] * local[2]
                last_err[a] = local[a]
            for a in range(3):
                base[k, a] += r[a, 0] * step[0] + r[a, 1] * step[1] + r[a, 2] * step[2]
            learn = reached
            done += 1
        iterations[k] = done
        if not converged[k]:
            h[:] = jac_inv
