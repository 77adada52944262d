"""Multi-body dynamics of a walked trajectory: finite-difference velocities, the real robot's ZMP, support polygons.

The ZMP is the one of the full multi-body model (Pinocchio RNEA with q, qdot, qddot), not the cart-table one:
RNEA gives, at every tick, the 6-D wrench that the ground must apply to the free-flyer (base) joint; moved to the
world origin, its moment gives the centre of pressure on the ground plane z = 0 (the sole plane).
"""

from __future__ import annotations

import numba
import numpy as np
import pinocchio as pin

from pipeline.robot.kinematics import chain_arrays, inertia_arrays, quat_to_rot


def finite_difference_derivatives(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocities v (n, nv) and accelerations a (n, nv) of a free-flyer trajectory q (n, nq) sampled every dt s.

    Central differences inside, one-sided at the ends (``numpy.gradient``'s rule), in Pinocchio's convention: the
    free-flyer's linear and angular velocities are expressed in the base frame (omega = vee(R^T dR/dt)). Joint
    velocities in rad/s, accelerations in rad/s^2. Needs n >= 2.
    """
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=np.float64)
    if q.shape[0] < 2:
        raise ValueError("finite_difference_derivatives: need at least 2 configurations")
    return _finite_differences(q, quat_to_rot(q[:, 3:7]), float(dt))


@numba.njit(cache=True)
def _gradient(f, dt):  # pragma: no cover - compiled
    """numpy.gradient(f, dt, axis=0) for (n, m) samples: central inside, one-sided at the ends.

    Element by element (a row expression per tick would allocate a temporary per tick)."""
    n, m = f.shape
    out = np.empty_like(f)
    two_dt = 2.0 * dt
    for j in range(m):
        out[0, j] = (f[1, j] - f[0, j]) / dt
        out[n - 1, j] = (f[n - 1, j] - f[n - 2, j]) / dt
    for k in range(1, n - 1):
        for j in range(m):
            out[k, j] = (f[k + 1, j] - f[k - 1, j]) / two_dt
    return out


@numba.njit(cache=True)
def _finite_differences(q, rot, dt):  # pragma: no cover - compiled
    n, nv = q.shape[0], q.shape[1] - 1
    v = np.empty((n, nv))
    lin_world = _gradient(q[:, :3].copy(), dt)
    rdot = _gradient(rot.reshape(n, 9), dt).reshape(n, 3, 3)
    skew = np.empty((3, 3))
    for k in range(n):
        for a in range(3):
            s = 0.0
            for b in range(3):
                s += rot[k, b, a] * lin_world[k, b]
            v[k, a] = s
            for c in range(3):
                s = 0.0
                for b in range(3):
                    s += rot[k, b, a] * rdot[k, b, c]
                skew[a, c] = s
        v[k, 3] = 0.5 * (skew[2, 1] - skew[1, 2])
        v[k, 4] = 0.5 * (skew[0, 2] - skew[2, 0])
        v[k, 5] = 0.5 * (skew[1, 0] - skew[0, 1])
    v[:, 6:] = _gradient(q[:, 7:].copy(), dt)
    return v, _gradient(v, dt)


def base_wrenches(model: pin.Model, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """(n, 6) RNEA free-flyer wrench (force N, moment N m) in the base frame at the base origin, per tick.

    The recursive Newton-Euler algorithm of a free-flyer + revolute tree, compiled over all ticks: equal to
    ``pinocchio.rnea(model, data, q[k], v[k], a[k])[:6]`` to rounding (tests/oracle/test_dynamics.py).
    """
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=np.float64)
    v = np.ascontiguousarray(np.atleast_2d(v), dtype=np.float64)
    a = np.ascontiguousarray(np.atleast_2d(a), dtype=np.float64)
    kinds, parents, idx_q, idx_v, place_rot, place_pos = chain_arrays(model)
    mass, lever, inertia = inertia_arrays(model)
    return _rnea_base_wrench(q, v, a, kinds, parents, idx_q, idx_v, place_rot, place_pos, mass, lever, inertia,
                             -np.asarray(model.gravity.linear, dtype=np.float64))


@numba.njit(cache=True)
def _rnea_base_wrench(q, v, a, kinds, parents, idx_q, idx_v, place_rot, place_pos, mass, lever, inertia,
                      gravity_acc):  # pragma: no cover - compiled
    """Featherstone's RNEA in Pinocchio's conventions: motions (linear, angular) in each joint's frame."""
    n, nj = q.shape[0], kinds.size
    out = np.empty((n, 6))
    rot = np.empty((nj, 3, 3))  # parent <- joint rotation
    pos = np.empty((nj, 3))  # joint origin in the parent frame
    vel = np.zeros((nj, 6))
    acc = np.zeros((nj, 6))
    force = np.zeros((nj, 6))
    local = np.empty((3, 3))
    identity = np.ones(nj, dtype=np.bool_)  # joint placements without rotation
    for j in range(nj):
        for r in range(3):
            for col in range(3):
                if place_rot[j, r, col] != (1.0 if r == col else 0.0):
                    identity[j] = False
    for k in range(n):
        acc[0, 0], acc[0, 1], acc[0, 2] = gravity_acc[0], gravity_acc[1], gravity_acc[2]
        for j in range(1, nj):
            p = parents[j]
            iq, iv, kind = idx_q[j], idx_v[j], kinds[j]
            if kind == 1:
                x, y, z, w = q[k, iq + 3], q[k, iq + 4], q[k, iq + 5], q[k, iq + 6]
                local[0, 0] = 1 - 2 * (y * y + z * z)
                local[0, 1] = 2 * (x * y - z * w)
                local[0, 2] = 2 * (x * z + y * w)
                local[1, 0] = 2 * (x * y + z * w)
                local[1, 1] = 1 - 2 * (x * x + z * z)
                local[1, 2] = 2 * (y * z - x * w)
                local[2, 0] = 2 * (x * z - y * w)
                local[2, 1] = 2 * (y * z + x * w)
                local[2, 2] = 1 - 2 * (x * x + y * y)
            else:
                c, s = np.cos(q[k, iq]), np.sin(q[k, iq])
                for r in range(3):
                    for col in range(3):
                        local[r, col] = 0.0
                if kind == 2:
                    local[0, 0] = 1.0
                    local[1, 1], local[1, 2], local[2, 1], local[2, 2] = c, -s, s, c
                elif kind == 3:
                    local[1, 1] = 1.0
                    local[0, 0], local[0, 2], local[2, 0], local[2, 2] = c, s, -s, c
                else:
                    local[2, 2] = 1.0
                    local[0, 0], local[0, 1], local[1, 0], local[1, 1] = c, -s, s, c
            if identity[j]:  # the product below would give local to the bit
                for r in range(3):
                    pos[j, r] = place_pos[j, r]
                    for col in range(3):
                        rot[j, r, col] = local[r, col]
            else:
                for r in range(3):
                    pos[j, r] = place_pos[j, r]
                    for col in range(3):
                        rot[j, r, col] = place_rot[j, r, 0] * local[0, col] + place_rot[j, r, 1] * local[1, col] \
                            + place_rot[j, r, 2] * local[2, col]
            if kind == 1:
                for r in range(3):
                    pos[j, r] += place_rot[j, r, 0] * q[k, iq] + place_rot[j, r, 1] * q[k, iq + 1] \
                        + place_rot[j, r, 2] * q[k, iq + 2]
            px, py, pz = pos[j, 0], pos[j, 1], pos[j, 2]
            # X^-1 (l, w) = (R^T (l - p x w), R^T w), for the parent's velocity and acceleration.
            for src in (vel, acc):
                wx, wy, wz = src[p, 3], src[p, 4], src[p, 5]
                lx = src[p, 0] - (py * wz - pz * wy)
                ly = src[p, 1] - (pz * wx - px * wz)
                lz = src[p, 2] - (px * wy - py * wx)
                for r in range(3):
                    src[j, r] = rot[j, 0, r] * lx + rot[j, 1, r] * ly + rot[j, 2, r] * lz
                    src[j, 3 + r] = rot[j, 0, r] * wx + rot[j, 1, r] * wy + rot[j, 2, r] * wz
            if kind == 1:
                for r in range(6):
                    vel[j, r] = v[k, iv + r]  # the free flyer's velocity is given in its own frame
                    acc[j, r] += a[k, iv + r]
            else:
                axis = kind - 2
                qd = v[k, iv]
                vel[j, 3 + axis] += qd
                # bias v_j x (0, e qd) = (v_lin x e qd, w x e qd); e x-, y- or z-axis
                for part in range(2):
                    o = 3 * part
                    ux, uy, uz = vel[j, o], vel[j, o + 1], vel[j, o + 2]
                    if axis == 0:
                        acc[j, o + 1] += uz * qd
                        acc[j, o + 2] -= uy * qd
                    elif axis == 1:
                        acc[j, o] -= uz * qd
                        acc[j, o + 2] += ux * qd
                    else:
                        acc[j, o] += uy * qd
                        acc[j, o + 1] -= ux * qd
                acc[j, 3 + axis] += a[k, iv]
            # f_j = I a_j + v_j x* (I v_j), with I (l, w) = (m (l - c x w), I_c w + c x m (l - c x w)).
            m = mass[j]
            cx, cy, cz = lever[j, 0], lever[j, 1], lever[j, 2]
            for part in range(2):
                src = vel if part == 0 else acc
                lx, ly, lz, wx, wy, wz = src[j, 0], src[j, 1], src[j, 2], src[j, 3], src[j, 4], src[j, 5]
                hx = m * (lx - (cy * wz - cz * wy))
                hy = m * (ly - (cz * wx - cx * wz))
                hz = m * (lz - (cx * wy - cy * wx))
                ax_ = inertia[j, 0, 0] * wx + inertia[j, 0, 1] * wy + inertia[j, 0, 2] * wz + (cy * hz - cz * hy)
                ay_ = inertia[j, 1, 0] * wx + inertia[j, 1, 1] * wy + inertia[j, 1, 2] * wz + (cz * hx - cx * hz)
                az_ = inertia[j, 2, 0] * wx + inertia[j, 2, 1] * wy + inertia[j, 2, 2] * wz + (cx * hy - cy * hx)
                if part == 0:
                    # v x* h = (w x h_lin, w x h_ang + l x h_lin)
                    force[j, 0] = wy * hz - wz * hy
                    force[j, 1] = wz * hx - wx * hz
                    force[j, 2] = wx * hy - wy * hx
                    force[j, 3] = wy * az_ - wz * ay_ + (ly * hz - lz * hy)
                    force[j, 4] = wz * ax_ - wx * az_ + (lz * hx - lx * hz)
                    force[j, 5] = wx * ay_ - wy * ax_ + (lx * hy - ly * hx)
                else:
                    force[j, 0] += hx
                    force[j, 1] += hy
                    force[j, 2] += hz
                    force[j, 3] += ax_
                    force[j, 4] += ay_
                    force[j, 5] += az_
        # Backward pass: f_p += X f_j = (R f, R n + p x R f).
        for j in range(nj - 1, 0, -1):
            p = parents[j]
            if p == 0:
                continue
            fx = rot[j, 0, 0] * force[j, 0] + rot[j, 0, 1] * force[j, 1] + rot[j, 0, 2] * force[j, 2]
            fy = rot[j, 1, 0] * force[j, 0] + rot[j, 1, 1] * force[j, 1] + rot[j, 1, 2] * force[j, 2]
            fz = rot[j, 2, 0] * force[j, 0] + rot[j, 2, 1] * force[j, 1] + rot[j, 2, 2] * force[j, 2]
            nx = rot[j, 0, 0] * force[j, 3] + rot[j, 0, 1] * force[j, 4] + rot[j, 0, 2] * force[j, 5]
            ny = rot[j, 1, 0] * force[j, 3] + rot[j, 1, 1] * force[j, 4] + rot[j, 1, 2] * force[j, 5]
            nz = rot[j, 2, 0] * force[j, 3] + rot[j, 2, 1] * force[j, 4] + rot[j, 2, 2] * force[j, 5]
            px, py, pz = pos[j, 0], pos[j, 1], pos[j, 2]
            force[p, 0] += fx
            force[p, 1] += fy
            force[p, 2] += fz
            force[p, 3] += nx + (py * fz - pz * fy)
            force[p, 4] += ny + (pz * fx - px * fz)
            force[p, 5] += nz + (px * fy - py * fx)
        for j in range(1, nj):
            if kinds[j] == 1:
                out[k] = force[j]
    return out


def multibody_zmp(model: pin.Model, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ZMP (n, 2) m on the plane z = 0, and the vertical ground force (n,) N, of the multi-body model.

    Where the vertical force is not positive (the robot would have to be pulled down) the ZMP is undefined
    and returned as NaN.
    """
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=np.float64)
    return _zmp_of_wrenches(q, quat_to_rot(q[:, 3:7]), base_wrenches(model, q, v, a))


@numba.njit(cache=True)
def _zmp_of_wrenches(q, rot, wrench):  # pragma: no cover - compiled
    """Base-frame wrenches at the base origin moved to the world origin: force f = R f_b, moment
    n = R n_b + p x f; the centre of pressure on z = 0 is (-n_y / f_z, n_x / f_z)."""
    n = q.shape[0]
    zmp = np.empty((n, 2))
    fz_out = np.empty(n)
    for k in range(n):
        f = np.zeros(3)
        m = np.zeros(3)
        for a in range(3):
            for b in range(3):
                f[a] += rot[k, a, b] * wrench[k, b]
                m[a] += rot[k, a, b] * wrench[k, 3 + b]
        px, py, pz = q[k, 0], q[k, 1], q[k, 2]
        mx = m[0] + (py * f[2] - pz * f[1])
        my = m[1] + (pz * f[0] - px * f[2])
        fz_out[k] = f[2]
        if f[2] > 0:
            zmp[k, 0] = -my / f[2]
            zmp[k, 1] = mx / f[2]
        else:
            zmp[k, 0] = zmp[k, 1] = np.nan
    return zmp, fz_out


def sole_corners(center: np.ndarray, sole_x: tuple[float, float], sole_y: tuple[float, float],
                 yaw: float = 0.0) -> np.ndarray:
    """(4, 2) corners, m, of a flat sole rectangle [sole_x] x [sole_y] of its own frame, that frame at ``center``
    (2,), m, turned by ``yaw``, rad, about z."""
    (x0, x1), (y0, y1) = sole_x, sole_y
    local = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    if yaw != 0.0:
        c, s = np.cos(yaw), np.sin(yaw)
        local = local @ np.array([[c, s], [-s, c]])  # rows times R^T: each corner turned by R
    return np.asarray(center)[None, :2] + local


def convex_polygon(points: np.ndarray) -> np.ndarray:
    """(m, 2) counter-clockwise convex hull of ``points`` (k, 2)."""
    hull = _convex_polygon(np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2))
    if hull.shape[0] < 3:
        raise ValueError("convex_polygon: the points span no area")
    return hull


@numba.njit(cache=True)
def _convex_polygon(points):  # pragma: no cover - compiled
    """Andrew's monotone chain on a few points: sorted by (x, y), lower then upper chain, collinear points
    dropped; the first point of each chain is the last of the other."""
    k = points.shape[0]
    pts = points.copy()
    for i in range(1, k):  # insertion sort by (x, y)
        x, y = pts[i, 0], pts[i, 1]
        j = i - 1
        while j >= 0 and (pts[j, 0] > x or (pts[j, 0] == x and pts[j, 1] > y)):
            pts[j + 1, 0], pts[j + 1, 1] = pts[j, 0], pts[j, 1]
            j -= 1
        pts[j + 1, 0], pts[j + 1, 1] = x, y
    hull = np.empty((2 * k + 1, 2))
    size = 0
    for half in range(2):
        start = size
        for step in range(k):
            i = step if half == 0 else k - 1 - step
            px, py = pts[i, 0], pts[i, 1]
            while size - start >= 2 and ((hull[size - 1, 0] - hull[size - 2, 0]) * (py - hull[size - 2, 1])
                                         - (hull[size - 1, 1] - hull[size - 2, 1]) * (px - hull[size - 2, 0])) <= 0.0:
                size -= 1
            hull[size, 0], hull[size, 1] = px, py
            size += 1
        size -= 1  # each chain's last point starts the other chain
    return hull[:size].copy()


def signed_distance_to_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(n,) distance of ``points`` (n, 2) to the boundary of the convex CCW ``polygon`` (m, 2): > 0 inside, m.

    NaN points give NaN.
    """
    return _signed_distance_to_polygon(np.ascontiguousarray(points, dtype=np.float64),
                                       np.ascontiguousarray(polygon, dtype=np.float64))


@numba.njit(cache=True)
def _signed_distance_to_polygon(points, polygon):  # pragma: no cover - compiled
    n, m = points.shape[0], polygon.shape[0]
    out = np.empty(n)
    for k in range(n):
        px, py = points[k, 0], points[k, 1]
        if np.isnan(px) or np.isnan(py):
            out[k] = np.nan
            continue
        best = np.inf
        inside = True
        for i in range(m):
            ax, ay = polygon[i, 0], polygon[i, 1]
            j = i + 1 if i + 1 < m else 0
            ex, ey = polygon[j, 0] - ax, polygon[j, 1] - ay
            rx, ry = px - ax, py - ay
            s = min(max((rx * ex + ry * ey) / (ex * ex + ey * ey), 0.0), 1.0)
            dx, dy = rx - s * ex, ry - s * ey
            d = np.sqrt(dx * dx + dy * dy)
            if d < best:
                best = d
            if ex * ry - ey * rx < 0.0:
                inside = False
        out[k] = best if inside else -best
    return out
