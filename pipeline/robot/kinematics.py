"""Vectorised kinematics over whole trajectories: forward kinematics, CoM, and the closed-form leg IK.

Every function here works on a batch of n configurations at once (n = number of control ticks), with numpy
only, so a 600-tick trajectory costs a few hundred microseconds instead of 600 Python-level Pinocchio calls.
The forward kinematics reads joint placements, axes and inertias from the Pinocchio model, and is checked
against ``pinocchio.forwardKinematics`` / ``centerOfMass`` in ``tests/test_kinematics.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import pinocchio as pin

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
    x, y, z, w = np.moveaxis(np.asarray(quat_xyzw, dtype=np.float64), -1, 0)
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


def rotation_angle(rot: np.ndarray) -> np.ndarray:
    """(n,) angle in rad of the rotations (n, 3, 3) (0 for the identity).

    Uses atan2(|axis part|, cos part), accurate near 0 where arccos((tr - 1) / 2) bottoms out at ~1e-8 rad.
    """
    cos = 0.5 * (np.trace(rot, axis1=-2, axis2=-1) - 1.0)
    vee = np.stack([rot[..., 2, 1] - rot[..., 1, 2], rot[..., 0, 2] - rot[..., 2, 0], rot[..., 1, 0] - rot[..., 0, 1]], -1)
    return np.arctan2(0.5 * np.linalg.norm(vee, axis=-1), cos)


@dataclass(frozen=True)
class BatchKinematics:
    """Joint placements of a batch of configurations in the world frame.

    ``rotation`` is (n, njoints, 3, 3), ``translation`` (n, njoints, 3) in m; index 0 is the universe.
    """

    rotation: np.ndarray
    translation: np.ndarray


_KIND_CODE = {"JointModelFreeFlyer": 1, "JointModelRX": 2, "JointModelRY": 3, "JointModelRZ": 4}
_CHAINS: dict[int, tuple] = {}


def _chain_arrays(model: pin.Model) -> tuple:
    """Joint kinds, parents, q indices and fixed placements of ``model`` as arrays (cached per model)."""
    key = id(model)
    cached = _CHAINS.get(key)
    if cached is not None and cached[0] is model:
        return cached[1]
    kinds = np.zeros(model.njoints, dtype=np.int64)
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        if kind not in _KIND_CODE:
            raise ValueError(f"forward_kinematics: unsupported joint type {kind}")
        kinds[j] = _KIND_CODE[kind]
    arrays = (
        kinds,
        np.array(model.parents, dtype=np.int64),
        np.array([max(model.joints[j].idx_q, 0) for j in range(model.njoints)], dtype=np.int64),
        np.array([model.jointPlacements[j].rotation for j in range(model.njoints)]),
        np.array([model.jointPlacements[j].translation for j in range(model.njoints)]),
    )
    _CHAINS[key] = (model, arrays)
    return arrays


def forward_kinematics(model: pin.Model, q: np.ndarray) -> BatchKinematics:
    """World placement of every joint for the configurations ``q`` (n, nq) of a free-flyer + revolute model."""
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=np.float64)
    rot, pos = _forward_kinematics(q, *_chain_arrays(model))
    return BatchKinematics(rot, pos)


@numba.njit(cache=True)
def _forward_kinematics(q, kinds, parents, idx_q, place_rot, place_pos):  # pragma: no cover - compiled
    n, nj = q.shape[0], kinds.size
    rot = np.zeros((n, nj, 3, 3))
    pos = np.zeros((n, nj, 3))
    local = np.zeros((3, 3))
    fixed = np.zeros((3, 3))
    for k in range(n):
        for a in range(3):
            rot[k, 0, a, a] = 1.0
        for j in range(1, nj):
            p = parents[j]
            # fixed = R_parent @ R_placement ; pos_j = p_parent + R_parent @ t_placement
            for a in range(3):
                acc = pos[k, p, a]
                for b in range(3):
                    acc += rot[k, p, a, b] * place_pos[j, b]
                    v = 0.0
                    for c in range(3):
                        v += rot[k, p, a, c] * place_rot[j, c, b]
                    fixed[a, b] = v
                pos[k, j, a] = acc
            i = idx_q[j]
            kind = kinds[j]
            if kind == 1:
                x, y, z, w = q[k, i + 3], q[k, i + 4], q[k, i + 5], q[k, i + 6]
                local[0, 0] = 1 - 2 * (y * y + z * z)
                local[0, 1] = 2 * (x * y - z * w)
                local[0, 2] = 2 * (x * z + y * w)
                local[1, 0] = 2 * (x * y + z * w)
                local[1, 1] = 1 - 2 * (x * x + z * z)
                local[1, 2] = 2 * (y * z - x * w)
                local[2, 0] = 2 * (x * z - y * w)
                local[2, 1] = 2 * (y * z + x * w)
                local[2, 2] = 1 - 2 * (x * x + y * y)
                for a in range(3):
                    for b in range(3):
                        pos[k, j, a] += fixed[a, b] * q[k, i + b]
            else:
                c, s = np.cos(q[k, i]), np.sin(q[k, i])
                for a in range(3):
                    for b in range(3):
                        local[a, b] = 0.0
                if kind == 2:
                    local[0, 0] = 1.0
                    local[1, 1], local[1, 2], local[2, 1], local[2, 2] = c, -s, s, c
                elif kind == 3:
                    local[1, 1] = 1.0
                    local[0, 0], local[0, 2], local[2, 0], local[2, 2] = c, s, -s, c
                else:
                    local[2, 2] = 1.0
                    local[0, 0], local[0, 1], local[1, 0], local[1, 1] = c, -s, s, c
            for a in range(3):
                for b in range(3):
                    v = 0.0
                    for c in range(3):
                        v += fixed[a, c] * local[c, b]
                    rot[k, j, a, b] = v
    return rot, pos


def center_of_mass(model: pin.Model, kin: BatchKinematics) -> np.ndarray:
    """(n, 3) whole-body CoM, m, from batched joint placements."""
    masses = np.array([inertia.mass for inertia in model.inertias])
    levers = np.array([inertia.lever for inertia in model.inertias])  # (njoints, 3) in joint frames
    world_com = kin.translation + np.einsum("njab,jb->nja", kin.rotation, levers)
    return np.einsum("j,nja->na", masses, world_com) / masses.sum()


def frame_placement(model: pin.Model, kin: BatchKinematics, frame_id: int) -> tuple[np.ndarray, np.ndarray]:
    """World rotation (n, 3, 3) and position (n, 3), m, of frame ``frame_id``."""
    frame = model.frames[frame_id]
    r_joint, p_joint = kin.rotation[:, frame.parentJoint], kin.translation[:, frame.parentJoint]
    return r_joint @ frame.placement.rotation, p_joint + r_joint @ frame.placement.translation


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
    a, b = leg.thigh, leg.shank
    hip = base_position + base_rotation @ leg.hip
    ankle = sole_position + sole_rotation[..., :, 2] * leg.ankle_to_sole
    # Hip centre seen from the ankle, in the sole frame.
    r = np.einsum("nba,nb->na", sole_rotation, hip - ankle)
    dist = np.linalg.norm(r, axis=1)
    reach = np.clip(dist, abs(a - b), a + b)
    overreach = np.abs(dist - reach)
    knee = np.arccos(np.clip((reach * reach - a * a - b * b) / (2 * a * b), -1.0, 1.0))
    ankle_roll = np.arctan2(r[:, 1], r[:, 2])
    beta = np.arctan2(r[:, 0], np.hypot(r[:, 1], r[:, 2]))
    gamma = np.arctan2(-a * np.sin(knee), a * np.cos(knee) + b)
    ankle_pitch = gamma - beta
    # Hip rotation Rz(q1) Rx(q2) Ry(q3) = R_base^T R_sole Rx(-q6) Ry(-(q4 + q5)).
    m = np.swapaxes(base_rotation, 1, 2) @ sole_rotation @ rot_x(-ankle_roll) @ rot_y(-(knee + ankle_pitch))
    hip_yaw = np.arctan2(-m[:, 0, 1], m[:, 1, 1])
    hip_roll = np.arctan2(m[:, 2, 1], np.hypot(m[:, 0, 1], m[:, 1, 1]))
    hip_pitch = np.arctan2(-m[:, 2, 0], m[:, 2, 2])
    joints = np.stack([hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll], axis=1)
    return joints, overreach

