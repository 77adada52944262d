"""Self-collision distances between the legs (and the waist against the legs) with coal, on convex hulls.

Approximation (stated; hulls against meshes in ``tests/oracle/test_collision.py``, timings in
``benchmarks/bench_f.py``): each link's collision mesh is replaced by
its convex hull (coal ``buildConvexRepresentation``). A hull contains its mesh, so the hull distance is never
larger than the mesh distance: the approximation is conservative (it can only call a step infeasible too early).
Mesh-to-mesh distance costs ~16 ms per configuration for the leg pairs; hulls cost ~3 us per pair.

The minimum over a whole trajectory covers every control tick, but without calling coal for every (tick, pair).
Two valid lower bounds of the signed hull distance d_p(k) of pair p at tick k are combined:

* spheres: each hull lies in a sphere (centre c, radius r) of its joint frame, so
  d_p(k) >= |c_a(k) - c_b(k)| - r_a - r_b (also when the hulls overlap: the sphere penetration bounds theirs);
* motion (Lipschitz in time): the distance only depends on the placement of body b in the frame of body a, and
  between two ticks no point of b moves in that frame by more than |delta(c_b^a)| + angle(delta R_b^a) r_b;
  with D_p the cumulated relative motion, d_p(k) >= d_p(e) - |D_p(k) - D_p(e)| for every tick e where d_p was
  computed exactly. (Common motion, e.g. the pelvis carrying both thighs, does not count.)

Per pair, the tick of smallest bound is evaluated exactly until the smallest bound is not below the smallest
distance found (a Piyavskii-Shubert search on the tick grid). The result is the exact minimum over all ticks
and pairs, to ``tolerance``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import coal
import numba
import numpy as np

from pipeline.robot.kinematics import BatchKinematics
from pipeline.robot.model import load_robot

LEFT_LEG = tuple(f"leg_left_{i}_link_0" for i in (3, 4, 5, 6))  # thigh, shank, ankle, foot
RIGHT_LEG = tuple(f"leg_right_{i}_link_0" for i in (3, 4, 5, 6))
WAIST = "base_link_0"
LOWER_LEGS = tuple(f"leg_{side}_{i}_link_0" for side in ("left", "right") for i in (4, 5, 6))


def default_pairs() -> list[tuple[str, str]]:
    """Left leg x right leg (thigh, shank, ankle, foot: 16 pairs) and the waist x both lower legs (6 pairs).

    The hip links (leg_*_1, leg_*_2) are left out: they touch the waist by construction and cannot reach the
    other leg. The waist is checked against the shank, ankle and foot of both legs (a knee raised high).
    """
    return [(a, b) for a in LEFT_LEG for b in RIGHT_LEG] + [(WAIST, b) for b in LOWER_LEGS]


@dataclass
class CollisionChecker:
    """Convex collision pairs of a robot, built once per process (coal objects cannot be pickled).

    Attributes:
        pairs: names of the geometry pairs.
        joints: (p, 2) parent joint of each geometry of each pair.
        rotations: (p, 2, 3, 3), translations: (p, 2, 3): geometry placement in its joint frame.
        centers: (p, 2, 3) bounding-sphere centres in the joint frames, m; radii: (p, 2), m.
    """

    pairs: list[tuple[str, str]]
    joints: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray
    centers: np.ndarray
    radii: np.ndarray
    hulls: list[tuple[coal.ConvexBase, coal.ConvexBase]]
    meshes: list[tuple[coal.CollisionGeometry, coal.CollisionGeometry]]

    def placements(self, kin: BatchKinematics) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (n, p, 2, 3, 3) and positions (n, p, 2, 3), m, of both geometries of every pair."""
        return _placements(kin.rotation, kin.translation, self.joints, self.rotations, self.translations)

    def distance_at(self, rot: np.ndarray, pos: np.ndarray, tick: int, pair: int, mesh: bool = False) -> float:
        """Signed distance, m, of ``pair`` at ``tick`` from :meth:`placements` (hulls, or meshes if ``mesh``)."""
        a, b = (self.meshes if mesh else self.hulls)[pair]
        request, result = coal.DistanceRequest(), coal.DistanceResult()
        request.enable_signed_distance = True
        ta = coal.Transform3s(rot[tick, pair, 0], pos[tick, pair, 0])
        tb = coal.Transform3s(rot[tick, pair, 1], pos[tick, pair, 1])
        return float(coal.distance(a, ta, b, tb, request, result))

    def lower_bounds(self, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """(n, p) bounding-sphere lower bounds of the signed hull distances, m."""
        return _sphere_bounds(rot, pos, self.centers, self.radii)

    def relative_motion(self, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """(n, p) cumulated motion bound D_p(k) of body b in the frame of body a since tick 0, m."""
        return _relative_motion(rot, pos, self.centers, self.radii)

    def min_distance(self, kin: BatchKinematics, tolerance: float = 1e-5) -> tuple[float, int, int, int]:
        """Smallest signed hull distance over all ticks and pairs: (distance m, tick, pair, coal calls).

        Exact to ``tolerance`` m: no (tick, pair) is closer than the returned distance minus ``tolerance``.
        """
        rot, pos = self.placements(kin)
        bounds = self.lower_bounds(rot, pos)
        motion = self.relative_motion(rot, pos)
        best, best_tick, best_pair, calls = np.inf, -1, -1, 0
        for pair in np.argsort(bounds.min(axis=0), kind="stable"):
            pair = int(pair)
            lb = bounds[:, pair].copy()
            cum = motion[:, pair]
            while True:
                tick = int(np.argmin(lb))
                if lb[tick] >= best - tolerance:
                    break
                d = self.distance_at(rot, pos, tick, pair)
                calls += 1
                if d < best:
                    best, best_tick, best_pair = d, tick, pair
                np.maximum(lb, d - np.abs(cum - cum[tick]), out=lb)
                lb[tick] = np.inf  # known exactly
        return best, best_tick, best_pair, calls

    def all_distances(self, kin: BatchKinematics, mesh: bool = False) -> np.ndarray:
        """(n, p) every signed distance, by brute force (for tests and the hull-error benchmark)."""
        rot, pos = self.placements(kin)
        n, p = rot.shape[:2]
        return np.array([[self.distance_at(rot, pos, k, i, mesh) for i in range(p)] for k in range(n)])


def _bounding_sphere(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of a sphere containing ``vertices`` (m, 3): the bounding-box centre (not minimal)."""
    center = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    return center, float(np.linalg.norm(vertices - center, axis=1).max()) + 1e-9


@functools.lru_cache(maxsize=4)
def collision_checker(robot_name: str = "talos", pairs: tuple[tuple[str, str], ...] | None = None) -> CollisionChecker:
    """Build (once per process) the convex collision pairs of ``robot_name``."""
    robot = load_robot(robot_name)
    geom_model = robot.collision_model
    pairs = list(pairs) if pairs is not None else default_pairs()
    hull_of: dict[str, tuple] = {}
    for name in {n for pair in pairs for n in pair}:
        gid = geom_model.getGeometryId(name)
        if gid >= len(geom_model.geometryObjects):
            raise ValueError(f"robot {robot_name!r} has no collision geometry {name!r}")
        obj = geom_model.geometryObjects[gid]
        mesh = obj.geometry
        mesh.buildConvexRepresentation(False)
        hull = mesh.convex
        verts = np.array(hull.points()) if hasattr(hull, "points") else np.array([hull.point(i) for i in range(hull.num_points)])
        # Sphere in the joint frame: the geometry placement maps mesh coordinates to the joint frame.
        center_local, radius = _bounding_sphere(verts)
        center = obj.placement.rotation @ center_local + obj.placement.translation
        hull_of[name] = (obj.parentJoint, obj.placement.rotation.copy(), obj.placement.translation.copy(), center, radius, hull, mesh)
    table = [[hull_of[a], hull_of[b]] for a, b in pairs]
    return CollisionChecker(
        pairs=pairs,
        joints=np.array([[s[0] for s in row] for row in table], dtype=np.int64),
        rotations=np.array([[s[1] for s in row] for row in table]),
        translations=np.array([[s[2] for s in row] for row in table]),
        centers=np.array([[s[3] for s in row] for row in table]),
        radii=np.array([[s[4] for s in row] for row in table]),
        hulls=[(row[0][5], row[1][5]) for row in table],
        meshes=[(row[0][6], row[1][6]) for row in table],
    )


# Compiled kernels: small 3x3 algebra over (ticks x pairs); einsum on these shapes costs milliseconds.


@numba.njit(cache=True)
def _placements(joint_rot, joint_pos, joints, geom_rot, geom_pos):  # pragma: no cover - compiled
    n, p = joint_rot.shape[0], joints.shape[0]
    rot = np.empty((n, p, 2, 3, 3))
    pos = np.empty((n, p, 2, 3))
    for k in range(n):
        for i in range(p):
            for s in range(2):
                j = joints[i, s]
                for a in range(3):
                    acc = joint_pos[k, j, a]
                    for b in range(3):
                        acc += joint_rot[k, j, a, b] * geom_pos[i, s, b]
                        v = 0.0
                        for c in range(3):
                            v += joint_rot[k, j, a, c] * geom_rot[i, s, c, b]
                        rot[k, i, s, a, b] = v
                    pos[k, i, s, a] = acc
    return rot, pos


@numba.njit(cache=True)
def _sphere_bounds(rot, pos, centers, radii):  # pragma: no cover - compiled
    n, p = rot.shape[0], rot.shape[1]
    out = np.empty((n, p))
    for k in range(n):
        for i in range(p):
            sq = 0.0
            for a in range(3):
                ca = pos[k, i, 0, a]
                cb = pos[k, i, 1, a]
                for b in range(3):
                    ca += rot[k, i, 0, a, b] * centers[i, 0, b]
                    cb += rot[k, i, 1, a, b] * centers[i, 1, b]
                sq += (ca - cb) ** 2
            out[k, i] = np.sqrt(sq) - radii[i, 0] - radii[i, 1]
    return out


@numba.njit(cache=True)
def _relative_motion(rot, pos, centers, radii):  # pragma: no cover - compiled
    n, p = rot.shape[0], rot.shape[1]
    out = np.zeros((n, p))
    rel = np.empty((n, 3, 3))
    ctr = np.empty((n, 3))
    for i in range(p):
        for k in range(n):
            # rel = R_a^T R_b ; ctr = R_a^T (p_b - p_a) + rel c_b
            for a in range(3):
                for b in range(3):
                    v = 0.0
                    for c in range(3):
                        v += rot[k, i, 0, c, a] * rot[k, i, 1, c, b]
                    rel[k, a, b] = v
            for a in range(3):
                v = 0.0
                for c in range(3):
                    v += rot[k, i, 0, c, a] * (pos[k, i, 1, c] - pos[k, i, 0, c])
                for b in range(3):
                    v += rel[k, a, b] * centers[i, 1, b]
                ctr[k, a] = v
        for k in range(1, n):
            d = 0.0
            tr = 0.0
            for a in range(3):
                d += (ctr[k, a] - ctr[k - 1, a]) ** 2
                for c in range(3):
                    tr += rel[k - 1, c, a] * rel[k, c, a]
            cos = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
            # arccos is inaccurate near 0 by ~1e-8 rad: add that, both terms must be upper bounds.
            out[k, i] = out[k - 1, i] + np.sqrt(d) + (np.arccos(cos) + 1e-8) * radii[i, 1]
    return out
