"""Self-collision distances between the legs (and the waist against the legs) with coal, on convex hulls.

Approximation (stated; hulls against meshes in ``tests/oracle/test_collision.py``, timings in
``benchmarks/bench_f.py``): each link's collision mesh is replaced by its convex hull: the mesh itself where it
is convex (Talos's: coal ``buildConvexRepresentation``), else the hull coal computes with qhull
(``buildConvexHull``; Romeo's meshes are not convex, and coal's support search on a non-convex vertex set stops at
local maxima: two overlapping feet came out 3 cm apart). A hull contains its mesh, so the hull distance is never
larger than the mesh distance: the approximation is conservative (it can only call a step infeasible too early).
Mesh-to-mesh distance costs ~16 ms per configuration for the leg pairs; hulls cost ~3 us per pair.

The minimum over a whole trajectory covers every control tick, but without calling coal for every (tick, pair).
Three valid lower bounds of the signed hull distance d_p(k) of pair p at tick k are combined:

* spheres: each hull lies in a sphere (centre c, radius r) of its geometry frame, so
  d_p(k) >= |c_a(k) - c_b(k)| - r_a - r_b (also when the hulls overlap: the sphere penetration bounds theirs);
* motion (Lipschitz in time): the distance only depends on the placement of body b in the frame of body a, and
  between two ticks no point of b moves in that frame by more than |delta(c_b^a)| + angle(delta R_b^a) r_b;
  with D_p the cumulated relative motion, d_p(k) >= d_p(e) - |D_p(k) - D_p(e)| for every tick e where d_p was
  computed exactly. (Common motion, e.g. the pelvis carrying both thighs, does not count.)
* support planes: a signed distance between convex sets is the largest gap over all unit directions u of
  min_{y in B} u.y - max_{x in A} u.x, so the gap along any fixed u is a lower bound. After an exact evaluation at
  tick e, u = the direction between its closest points (in a's frame) gives d_p(e) exactly at e and stays tight
  while b moves little in a's frame; it is applied at the ticks where b's rotation keeps u within ``GAP_CONE`` of
  its direction at e, scanning only the vertices of b that can support such directions.

Per pair, the tick of smallest bound is evaluated exactly until the smallest bound is not below the smallest
distance found (a Piyavskii-Shubert search on the tick grid). The result is the exact minimum over all ticks
and pairs, to ``tolerance``. On Talos walks this takes about 45 coal calls per step instead of 330 with the first
two bounds alone (14 900 for brute force).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import coal
import numba
import numpy as np

from pipeline.robot.kinematics import BatchKinematics
from pipeline.robot.model import load_robot


def default_pairs(robot_name: str = "talos") -> list[tuple[str, str]]:
    """The leg pairs of the robot's description: for Talos, left leg x right leg (thigh, shank, ankle, foot: 16
    pairs) and the waist x both lower legs (6 pairs).

    The hip links are left out: they touch the waist by construction and cannot reach the other leg. The waist is
    checked against the shank, ankle and foot of both legs (a knee raised high).
    """
    return list(load_robot(robot_name).description.collision.pairs())


@dataclass
class CollisionChecker:
    """Convex collision pairs of a robot, built once per process (coal objects cannot be pickled).

    Attributes:
        pairs: names of the geometry pairs.
        joints: (p, 2) parent joint of each geometry of each pair.
        rotations: (p, 2, 3, 3), translations: (p, 2, 3): geometry placement in its joint frame.
        centers: (p, 2, 3) bounding-sphere centres in the geometry frames, m; radii: (p, 2), m.
        hulls, vertices: coal hulls of each pair and their vertices (v, 3) in the geometry frames, m.
    """

    pairs: list[tuple[str, str]]
    joints: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray
    centers: np.ndarray
    radii: np.ndarray
    hulls: list[tuple[coal.ConvexBase, coal.ConvexBase]]
    vertices: list[tuple[np.ndarray, np.ndarray]]
    meshes: list[tuple[coal.CollisionGeometry, coal.CollisionGeometry]]

    def __post_init__(self) -> None:
        # Per pair, what the search loop passes to the compiled kernel (no indexing per coal call).
        self._centers_b = [np.ascontiguousarray(c) for c in self.centers[:, 1]]
        self._radii_b = [float(r) for r in self.radii[:, 1]]
        self._joint_centers = np.einsum("psab,psb->psa", self.rotations, self.centers) + self.translations
        # coal's functor of a pair, its solver set up once: ~1.5 us cheaper per call than coal.distance, same
        # distances (the search against brute-force coal.distance in tests/oracle/test_collision.py).
        self._distance_fns = [coal.ComputeDistance(a, b) for a, b in self.hulls]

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

    def lower_bounds(self, kin: BatchKinematics) -> np.ndarray:
        """(n, p) bounding-sphere lower bounds of the signed hull distances, m."""
        return _sphere_bounds(kin.rotation, kin.translation, self.joints, self._joint_centers, self.radii)

    def pair_frames(self, kin: BatchKinematics, pair: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Placement of geometry b in the frame of geometry a for every tick (rotations (n, 3, 3), positions (n, 3),
        m), and the cumulated motion bound D(k) (n,), m, of b in that frame since tick 0."""
        return _pair_frame(kin.rotation, kin.translation, self.joints[pair], self.rotations[pair],
                           self.translations[pair], self.centers[pair, 1], float(self.radii[pair, 1]))

    def relative_motion(self, kin: BatchKinematics) -> np.ndarray:
        """(n, p) cumulated motion bound D_p(k) of body b in the frame of body a since tick 0, m."""
        return np.stack([self.pair_frames(kin, i)[2] for i in range(len(self.pairs))], axis=1)

    def min_distance(self, kin: BatchKinematics, tolerance: float = 1e-5) -> tuple[float, int, int, int]:
        """Smallest signed hull distance over all ticks and pairs: (distance m, tick, pair, coal calls).

        Exact to ``tolerance`` m: no (tick, pair) is closer than the returned distance minus ``tolerance``.
        """
        bounds = self.lower_bounds(kin)
        request, result = coal.DistanceRequest(), coal.DistanceResult()
        request.enable_signed_distance = True
        identity, transform = coal.Transform3s(), coal.Transform3s
        best, best_tick, best_pair, calls = np.inf, -1, -1, 0
        for pair in np.argsort(bounds.min(axis=0), kind="stable").tolist():
            lb = bounds[:, pair].copy()
            tick = int(np.argmin(lb))
            if lb[tick] >= best - tolerance:
                continue
            rel_rot, rel_pos, cum = self.pair_frames(kin, pair)
            distance = self._distance_fns[pair]
            verts_a, verts_b = self.vertices[pair]
            center_b, radius_b = self._centers_b[pair], self._radii_b[pair]
            while lb[tick] < best - tolerance:
                result.clear()
                d = distance(identity, transform(rel_rot[tick], rel_pos[tick]), request, result)
                calls += 1
                if d < best:
                    best, best_tick, best_pair = d, tick, pair
                tick = _tighten(lb, cum, tick, d, best - tolerance, result.getNearestPoint1(),
                                result.getNearestPoint2(), result.normal, verts_a, verts_b, center_b, radius_b,
                                rel_rot, rel_pos, GAP_CONE)
        return float(best), best_tick, best_pair, calls

    def all_distances(self, kin: BatchKinematics, mesh: bool = False) -> np.ndarray:
        """(n, p) every signed distance, by brute force (for tests and the hull-error benchmark)."""
        rot, pos = self.placements(kin)
        n, p = rot.shape[:2]
        return np.array([[self.distance_at(rot, pos, k, i, mesh) for i in range(p)] for k in range(n)])


def _is_convex(vertices: np.ndarray) -> bool:
    """Whether every vertex (m, 3) is a vertex of the convex hull (the mesh is its own hull)."""
    import scipy.spatial

    return scipy.spatial.ConvexHull(vertices).vertices.size == np.unique(vertices, axis=0).shape[0]


def _bounding_sphere(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of a sphere containing ``vertices`` (m, 3): the bounding-box centre (not minimal)."""
    center = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    return center, float(np.linalg.norm(vertices - center, axis=1).max()) + 1e-9


@functools.lru_cache(maxsize=4)
def collision_checker(robot_name: str = "talos", pairs: tuple[tuple[str, str], ...] | None = None) -> CollisionChecker:
    """Build (once per process) the convex collision pairs of ``robot_name``."""
    robot = load_robot(robot_name)
    geom_model = robot.collision_model
    pairs = list(pairs) if pairs is not None else default_pairs(robot_name)
    body: dict[str, dict] = {}
    for name in {n for pair in pairs for n in pair}:
        gid = geom_model.getGeometryId(name)
        if gid >= len(geom_model.geometryObjects):
            raise ValueError(f"robot {robot_name!r} has no collision geometry {name!r}")
        obj = geom_model.geometryObjects[gid]
        mesh = obj.geometry
        mesh.buildConvexRepresentation(False)
        if not _is_convex(np.array(mesh.vertices())):
            mesh.buildConvexHull(True, "Qt")  # a true hull: its vertices' support search is exact
        hull = mesh.convex
        if hasattr(hull, "points"):
            verts = np.array(hull.points())
        else:
            verts = np.array([hull.point(i) for i in range(hull.num_points)])
        center, radius = _bounding_sphere(verts)  # in the geometry frame, like the hull's vertices
        body[name] = dict(joint=obj.parentJoint, rotation=obj.placement.rotation.copy(),
                          translation=obj.placement.translation.copy(), center=center, radius=radius, hull=hull,
                          mesh=mesh, vertices=np.ascontiguousarray(verts, dtype=np.float64))

    def column(key: str) -> list:
        return [[body[a][key], body[b][key]] for a, b in pairs]

    return CollisionChecker(
        pairs=pairs,
        joints=np.array(column("joint"), dtype=np.int64),
        rotations=np.array(column("rotation")),
        translations=np.array(column("translation")),
        centers=np.array(column("center")),
        radii=np.array(column("radius")),
        hulls=[tuple(x) for x in column("hull")],
        vertices=[tuple(x) for x in column("vertices")],
        meshes=[tuple(x) for x in column("mesh")],
    )


# Compiled kernels: small 3x3 algebra over (ticks x pairs); einsum on these shapes costs milliseconds.


@numba.njit(cache=True)
def _unit_direction(point_a, point_b, normal):  # pragma: no cover - compiled
    """(3,) unit direction from a's closest point to b's (coal's normal when they coincide), or zeros if neither
    is defined: the gap bound is then not used."""
    gap = point_b - point_a
    norm = np.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2])
    if norm <= 1e-9:
        gap = normal.copy()
        norm = np.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2])
    if np.isfinite(norm) and norm > 1e-9:
        return gap / norm
    return np.zeros(3)


GAP_CONE = 0.1
"""Directions within this distance (unit vectors, ~rad) of the one of an exact evaluation reuse its support."""


@numba.njit(cache=True)
def _tighten(lb, cum, tick, distance, threshold, point_a, point_b, normal, verts_a, verts_b, center_b, radius_b,
             rel_rot, rel_pos, cone):  # pragma: no cover - compiled
    """Raise the lower bounds ``lb`` (n,) of one pair's distance after its exact ``distance`` at ``tick`` (closest
    points ``point_a``, ``point_b`` and ``normal`` of coal's result, frame of a); mark ``tick`` known (inf); return
    the tick of the smallest bound.

    Two bounds, both valid for signed distances of convex sets:

    * motion: ``distance - |cum[k] - cum[tick]|``;
    * gap along a fixed unit direction ``u`` (frame of a): min over b's vertices of u . y minus max over a's
      vertices of u . x. A signed distance is the largest such gap over all directions, so any one is a lower
      bound, and ``u`` from the closest points at ``tick`` makes it tight while the pair moves little. It is
      computed where the motion bound leaves ``lb[k]`` below ``threshold`` and u seen from b, w_k = R_k^T u, is
      within ``cone`` of w_tick. Then only the vertices y with w_tick . y <= min + 2 |w_k - w_tick| radius_b can be
      the minimiser (``radius_b``: sphere of b's vertices around ``center_b``), so only those are scanned, in
      order of w_tick . y.
    """
    u = _unit_direction(point_a, point_b, normal)
    use_gap = u[0] * u[0] + u[1] * u[1] + u[2] * u[2] > 0.5  # a zero u (no direction known) bounds nothing
    support_a = -np.inf
    for v in range(verts_a.shape[0]):
        s = u[0] * verts_a[v, 0] + u[1] * verts_a[v, 1] + u[2] * verts_a[v, 2]
        if s > support_a:
            support_a = s
    we = np.empty(3)
    for c in range(3):
        we[c] = rel_rot[tick, 0, c] * u[0] + rel_rot[tick, 1, c] * u[1] + rel_rot[tick, 2, c] * u[2]
    nv = verts_b.shape[0]
    proj = np.empty(nv)
    low_e = np.inf
    for v in range(nv):
        proj[v] = we[0] * verts_b[v, 0] + we[1] * verts_b[v, 1] + we[2] * verts_b[v, 2]
        if proj[v] < low_e:
            low_e = proj[v]
    keep = np.empty(nv, dtype=np.int64)
    m = 0
    for v in range(nv):
        if proj[v] <= low_e + 2.0 * cone * radius_b:
            keep[m] = v
            m += 1
    keep = keep[:m][np.argsort(proj[keep[:m]])]  # by w_tick . y: each tick scans a prefix
    best_k, best_v = 0, np.inf
    for k in range(lb.size):
        bound = distance - abs(cum[k] - cum[tick])
        if bound > lb[k]:
            lb[k] = bound
        if k == tick:
            lb[k] = np.inf
        elif use_gap and lb[k] < threshold:
            w0 = rel_rot[k, 0, 0] * u[0] + rel_rot[k, 1, 0] * u[1] + rel_rot[k, 2, 0] * u[2]
            w1 = rel_rot[k, 0, 1] * u[0] + rel_rot[k, 1, 1] * u[1] + rel_rot[k, 2, 1] * u[2]
            w2 = rel_rot[k, 0, 2] * u[0] + rel_rot[k, 1, 2] * u[1] + rel_rot[k, 2, 2] * u[2]
            deviation2 = (w0 - we[0]) ** 2 + (w1 - we[1]) ** 2 + (w2 - we[2]) ** 2
            if deviation2 <= cone * cone:
                # |w_k - w_tick| <= delta: only vertices with w_tick . y <= min + 2 delta radius_b can be the
                # minimiser at k (1e-12 m of slack for the rounding of delta).
                limit = low_e + 2.0 * np.sqrt(deviation2) * radius_b + 1e-12
                # gap = low + w . c_b + u . p_k - support_a, non-decreasing in low: once the running minimum gives
                # no more than lb[k], the full scan cannot raise lb[k] and the scan stops.
                shift = w0 * center_b[0] + w1 * center_b[1] + w2 * center_b[2]
                low = np.inf
                for i in range(m):
                    v = keep[i]
                    if proj[v] > limit:
                        break
                    s = w0 * (verts_b[v, 0] - center_b[0]) + w1 * (verts_b[v, 1] - center_b[1]) \
                        + w2 * (verts_b[v, 2] - center_b[2])
                    if s < low:
                        low = s
                        if low + shift + u[0] * rel_pos[k, 0] + u[1] * rel_pos[k, 1] + u[2] * rel_pos[k, 2] \
                                - support_a <= lb[k]:
                            break
                gap = low + shift + u[0] * rel_pos[k, 0] + u[1] * rel_pos[k, 1] + u[2] * rel_pos[k, 2] - support_a
                if gap > lb[k]:
                    lb[k] = gap
        if lb[k] < best_v:
            best_k, best_v = k, lb[k]
    return best_k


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
def _sphere_bounds(joint_rot, joint_pos, joints, joint_centers, radii):  # pragma: no cover - compiled
    """(n, p) |c_a - c_b| - r_a - r_b, the bounding-sphere centres (given in their joint frames) in the world."""
    n, p = joint_rot.shape[0], joints.shape[0]
    out = np.empty((n, p))
    for k in range(n):
        for i in range(p):
            ja, jb = joints[i, 0], joints[i, 1]
            sq = 0.0
            for a in range(3):
                ca = joint_pos[k, ja, a]
                cb = joint_pos[k, jb, a]
                for b in range(3):
                    ca += joint_rot[k, ja, a, b] * joint_centers[i, 0, b]
                    cb += joint_rot[k, jb, a, b] * joint_centers[i, 1, b]
                sq += (ca - cb) ** 2
            out[k, i] = np.sqrt(sq) - radii[i, 0] - radii[i, 1]
    return out


@numba.njit(cache=True)
def _pair_frame(joint_rot, joint_pos, joints, geom_rot, geom_pos, center_b, radius_b):  # pragma: no cover
    """Placement of geometry b in the frame of geometry a at every tick (rel_rot (n, 3, 3), rel_pos (n, 3)), and
    the cumulated motion bound (n,), m: the centre's displacement plus the rotation angle times b's radius.

    With G the geometry placements in their joints: rel = G_a^-1 (J_a^-1 J_b) G_b."""
    n = joint_rot.shape[0]
    ja, jb = joints[0], joints[1]
    ga_rot, gb_rot, ga_pos, gb_pos = geom_rot[0], geom_rot[1], geom_pos[0], geom_pos[1]
    identity = True
    for s in range(2):
        for a in range(3):
            if geom_pos[s, a] != 0.0:
                identity = False
            for b in range(3):
                if geom_rot[s, a, b] != (1.0 if a == b else 0.0):
                    identity = False
    rel_rot = np.empty((n, 3, 3))
    rel_pos = np.empty((n, 3))
    motion = np.zeros(n)
    jr = np.empty((3, 3))
    jp = np.empty(3)
    tmp = np.empty((3, 3))
    prev = np.empty(3)
    ctr = np.empty(3)
    for k in range(n):
        # joint b in joint a: jr = Ja^T Jb, jp = Ja^T (pb - pa)
        for a in range(3):
            for b in range(3):
                jr[a, b] = joint_rot[k, ja, 0, a] * joint_rot[k, jb, 0, b] + joint_rot[k, ja, 1, a] \
                    * joint_rot[k, jb, 1, b] + joint_rot[k, ja, 2, a] * joint_rot[k, jb, 2, b]
            jp[a] = joint_rot[k, ja, 0, a] * (joint_pos[k, jb, 0] - joint_pos[k, ja, 0]) \
                + joint_rot[k, ja, 1, a] * (joint_pos[k, jb, 1] - joint_pos[k, ja, 1]) \
                + joint_rot[k, ja, 2, a] * (joint_pos[k, jb, 2] - joint_pos[k, ja, 2])
        if identity:  # geometries at their joints' origins: the composition below would give jr, jp exactly
            for a in range(3):
                for b in range(3):
                    rel_rot[k, a, b] = jr[a, b]
                rel_pos[k, a] = jp[a]
        else:
            # geometry b in geometry a: Ga^T (jr Gb), Ga^T (jr gb + jp - ga)
            for a in range(3):
                v = jp[a] - ga_pos[a]
                for b in range(3):
                    tmp[a, b] = jr[a, 0] * gb_rot[0, b] + jr[a, 1] * gb_rot[1, b] + jr[a, 2] * gb_rot[2, b]
                    v += jr[a, b] * gb_pos[b]
                jp[a] = v
            for a in range(3):
                for b in range(3):
                    rel_rot[k, a, b] = ga_rot[0, a] * tmp[0, b] + ga_rot[1, a] * tmp[1, b] \
                        + ga_rot[2, a] * tmp[2, b]
                rel_pos[k, a] = ga_rot[0, a] * jp[0] + ga_rot[1, a] * jp[1] + ga_rot[2, a] * jp[2]
        for a in range(3):
            ctr[a] = rel_pos[k, a] + rel_rot[k, a, 0] * center_b[0] + rel_rot[k, a, 1] * center_b[1] \
                + rel_rot[k, a, 2] * center_b[2]
        if k > 0:
            d = 0.0
            tr = 0.0
            for a in range(3):
                d += (ctr[a] - prev[a]) ** 2
                for c in range(3):
                    tr += rel_rot[k - 1, c, a] * rel_rot[k, c, a]
            cos = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
            # arccos is inaccurate near 0 by ~1e-8 rad: add that, both terms must be upper bounds.
            motion[k] = motion[k - 1] + np.sqrt(d) + (np.arccos(cos) + 1e-8) * radius_b
        for a in range(3):
            prev[a] = ctr[a]
    return rel_rot, rel_pos, motion
