"""Multi-body dynamics of a walked trajectory: finite-difference velocities, the real robot's ZMP, support polygons.

The ZMP is the one of the full multi-body model (Pinocchio RNEA with q, qdot, qddot), not the cart-table one:
RNEA gives, at every tick, the 6-D wrench that the ground must apply to the free-flyer (base) joint; moved to the
world origin, its moment gives the centre of pressure on the ground plane z = 0 (the sole plane).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import scipy.spatial

from pipeline.robot.kinematics import quat_to_rot


def finite_difference_derivatives(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocities v (n, nv) and accelerations a (n, nv) of a free-flyer trajectory q (n, nq) sampled every dt s.

    Second-order central differences (one-sided at the ends), in Pinocchio's convention: the free-flyer's linear
    and angular velocities are expressed in the base frame. Joint velocities in rad/s, accelerations in rad/s^2.
    """
    n = q.shape[0]
    nv = q.shape[1] - 1
    v = np.empty((n, nv))
    rot = quat_to_rot(q[:, 3:7])
    lin_world = np.gradient(q[:, :3], dt, axis=0)
    v[:, :3] = np.einsum("nba,nb->na", rot, lin_world)
    # omega_body = vee(R^T R_dot).
    rdot = np.gradient(rot, dt, axis=0)
    skew = np.einsum("nba,nbc->nac", rot, rdot)
    v[:, 3:6] = 0.5 * np.stack([skew[:, 2, 1] - skew[:, 1, 2], skew[:, 0, 2] - skew[:, 2, 0], skew[:, 1, 0] - skew[:, 0, 1]], 1)
    v[:, 6:] = np.gradient(q[:, 7:], dt, axis=0)
    a = np.gradient(v, dt, axis=0)
    return v, a


def base_wrenches(model: pin.Model, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """(n, 6) RNEA free-flyer wrench (force N, moment N m) in the base frame at the base origin, per tick."""
    data = model.createData()
    out = np.empty((q.shape[0], 6))
    rnea = pin.rnea
    for k in range(q.shape[0]):
        out[k] = rnea(model, data, q[k], v[k], a[k])[:6]
    return out


def multibody_zmp(model: pin.Model, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ZMP (n, 2) m on the plane z = 0, and the vertical ground force (n,) N, of the multi-body model.

    Where the vertical force is not positive (the robot would have to be pulled down) the ZMP is undefined
    and returned as NaN.
    """
    wrench = base_wrenches(model, q, v, a)
    rot = quat_to_rot(q[:, 3:7])
    force = np.einsum("nab,nb->na", rot, wrench[:, :3])
    moment = np.einsum("nab,nb->na", rot, wrench[:, 3:]) + np.cross(q[:, :3], force)
    fz = force[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        zmp = np.stack([-moment[:, 1] / fz, moment[:, 0] / fz], axis=1)
    zmp[fz <= 0] = np.nan
    return zmp, fz


def sole_corners(center: np.ndarray, sole_x: tuple[float, float], sole_y: tuple[float, float]) -> np.ndarray:
    """(4, 2) corners of a flat, yaw-0 sole rectangle whose frame is at ``center`` (2,), m."""
    (x0, x1), (y0, y1) = sole_x, sole_y
    return np.asarray(center)[None, :2] + np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def convex_polygon(points: np.ndarray) -> np.ndarray:
    """(m, 2) counter-clockwise convex hull of ``points`` (k, 2)."""
    hull = scipy.spatial.ConvexHull(points)
    return points[hull.vertices]  # qhull gives 2-D hull vertices counter-clockwise


def signed_distance_to_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(n,) distance of ``points`` (n, 2) to the boundary of the convex CCW ``polygon`` (m, 2): > 0 inside, m.

    NaN points give NaN.
    """
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    edge = b - a  # (m, 2)
    rel = points[:, None, :] - a[None]  # (n, m, 2)
    t = np.clip(np.einsum("nmk,mk->nm", rel, edge) / np.einsum("mk,mk->m", edge, edge), 0.0, 1.0)
    closest = a[None] + t[..., None] * edge[None]
    dist = np.linalg.norm(points[:, None, :] - closest, axis=-1).min(axis=1)
    cross = edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]
    inside = np.all(cross >= 0.0, axis=1)
    out = np.where(inside, dist, -dist)
    out[np.isnan(points).any(axis=1)] = np.nan
    return out
