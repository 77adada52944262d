"""A walked step as a self-contained 3-D page: the robot's own meshes animated over the step, the CoM and
multi-body ZMP traces, the soles' support polygons on the ground, and what fails when the step is infeasible.

Viewer: meshcat (three.js), the viewer Pinocchio's ``MeshcatVisualizer`` drives, written here as a static page
(:mod:`pipeline.viewer.html`): one file, no server, no network; its "Open Controls" menu holds the animation's
play / pause / reset and a time slider. Frames are the trajectory's ticks nearest to ``fps`` frames a second (at
30 fps one tick in 6 or 7 of 5 ms: what is drawn is sampled, what is judged is every tick, by the oracle).

Colours: robot grey; the closest collision pair red when the step collides (collision term < 0), orange when it
is the limiting term; CoM trace blue (and its ground projection), multi-body ZMP trace orange (its worst tick a
red ball when the ZMP leaves the polygon), ZMP reference grey; on the ground the support polygons the oracle
judges the ZMP in: the support sole (green) in single support, the hull of the support sole and the swing sole's
start (light green) before, and of the support sole and the landing (dark green) after.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.gait.footsteps import step_poses
from pipeline.gait.walk import StepTrajectory
from pipeline.oracle.dynamics import sole_corners
from pipeline.params import OracleParams
from pipeline.viewer.html import write_page

GREY, RED, ORANGE, BLUE = 0xB8B8B8, 0xD62728, 0xFF7F0E, 0x1F77B4
SUPPORT, START, LANDING, REFERENCE = 0x2CA02C, 0x98DF8A, 0x1B5E20, 0x7F7F7F


@dataclass(frozen=True)
class StepVerdict:
    """What the oracle says of one walked step, as the page shows it.

    ``f``: the feasibility value; ``terms`` (7,) and ``ticks`` (7,) of :data:`pipeline.oracle.feasibility.TERM_NAMES`;
    ``zmp`` (n, 2) multi-body ZMP, m, and ``zmp_margin`` (n,) its signed distance to the support polygon, m;
    ``collision_pair`` the closest pair of geometries (names) at ``collision_tick`` and its distance, m.
    """

    f: float
    terms: np.ndarray
    ticks: np.ndarray
    zmp: np.ndarray
    zmp_margin: np.ndarray
    collision_pair: tuple[str, str]
    collision_tick: int
    collision_distance: float

    @property
    def limiting(self) -> str:
        from pipeline.oracle.feasibility import TERM_NAMES

        return TERM_NAMES[int(np.argmin(self.terms))]


def judge(traj: StepTrajectory, oracle: OracleParams, robot_name: str = "talos") -> StepVerdict:
    """The oracle's terms of ``traj`` with the per-tick multi-body ZMP and the closest collision pair."""
    from pipeline.oracle import dynamics
    from pipeline.oracle.collision import collision_checker
    from pipeline.oracle.feasibility import evaluate_trajectory, robot_oracle, support_polygon_margin
    from pipeline.robot import kinematics
    from pipeline.robot.model import load_robot

    oracle = robot_oracle(oracle, robot_name)

    model = load_robot(robot_name).model
    _, ticks, terms = evaluate_trajectory(traj, oracle, robot_name)
    v, a = dynamics.finite_difference_derivatives(traj.q, traj.params.control_period)
    zmp, _ = dynamics.multibody_zmp(model, traj.q, v, a)
    checker = collision_checker(robot_name)
    distance, tick, pair, _ = checker.min_distance(kinematics.forward_kinematics(model, traj.q),
                                                   oracle.collision_tolerance)
    return StepVerdict(float(terms.min()), terms, ticks, zmp, support_polygon_margin(traj, zmp, oracle),
                       checker.pairs[pair], int(tick), float(distance))


def _geometry(obj) -> tuple[object, np.ndarray]:
    """(meshcat geometry, its fixed transform (4, 4) in the geometry frame) of a Pinocchio geometry object: a mesh
    file (stl, dae, obj) scaled by its mesh scale, or a box, sphere or cylinder (coal's along z, meshcat's along
    y). ``ValueError`` for anything else."""
    import coal
    import meshcat.geometry as g

    shape = obj.geometry
    if isinstance(shape, coal.Box):
        return g.Box((2 * np.asarray(shape.halfSide)).tolist()), np.eye(4)
    if isinstance(shape, coal.Sphere):
        return g.Sphere(float(shape.radius)), np.eye(4)
    if isinstance(shape, coal.Cylinder):
        turn = np.eye(4)
        turn[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]  # y onto z
        return g.Cylinder(2 * float(shape.halfLength), float(shape.radius)), turn
    kind = Path(obj.meshPath).suffix.lower()
    loader = {".stl": g.StlMeshGeometry, ".dae": g.DaeMeshGeometry, ".obj": g.ObjMeshGeometry}.get(kind)
    if loader is None:
        raise ValueError(f"{obj.name}: geometry {obj.meshPath!r} is not drawn (stl, dae, obj, box, sphere, cylinder)")
    return loader.from_file(obj.meshPath), np.diag([*obj.meshScale, 1.0])


def _line(points: np.ndarray, color: int, loop: bool = False):
    import meshcat.geometry as g

    geometry = g.PointsGeometry(np.ascontiguousarray(points.T, dtype=np.float32))
    material = g.LineBasicMaterial(color=color, linewidth=2)
    return g.LineLoop(geometry, material) if loop else g.Line(geometry, material)


def _sole(pose: np.ndarray, oracle: OracleParams) -> np.ndarray:
    """(4, 3) corners of the sole at ``pose`` (x, y, yaw), 2 mm above the ground."""
    corners = sole_corners(pose[:2], oracle.sole_x, oracle.sole_y, pose[2])
    return np.column_stack([corners, np.full(4, 0.002)])


def _hull(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k, 3) the convex hull of two soles' corners (as the oracle's double-support polygon), on the ground."""
    from pipeline.oracle.dynamics import convex_polygon

    corners = convex_polygon(np.vstack([a, b])[:, :2])
    return np.column_stack([corners, np.full(len(corners), 0.002)])


def step_commands(traj: StepTrajectory, verdict: StepVerdict, oracle: OracleParams, robot_name: str = "talos",
                  fps: float = 30.0) -> list[dict]:
    """The meshcat commands (lowered dicts) of the page: meshes, their animation, traces, polygons, markers."""
    import meshcat.animation as ma
    import meshcat.commands as mc
    import meshcat.geometry as g
    import pinocchio as pin
    from meshcat.path import Path as ScenePath

    from pipeline.oracle.feasibility import robot_oracle
    from pipeline.robot.model import load_robot, load_visual_model

    oracle = robot_oracle(oracle, robot_name)
    model, visual = load_robot(robot_name).model, load_visual_model(robot_name)
    data, gdata = model.createData(), pin.GeometryData(visual)
    dt = traj.params.control_period
    frames = np.unique(np.round(np.arange(0.0, traj.duration + 1e-9, 1.0 / fps) / dt).astype(int))
    frames = frames[frames < traj.q.shape[0]]
    collides = verdict.terms[2] < 0
    hot = set(verdict.collision_pair) if collides or verdict.limiting == "collision" else set()
    commands, animation = [], ma.Animation(default_framerate=fps)
    paths = []
    for obj in visual.geometryObjects:
        path = ScenePath(("meshcat", "robot", obj.name))
        color = (RED if collides else ORANGE) if obj.name in hot else GREY
        geometry, fixed = _geometry(obj)
        commands.append(mc.SetObject(geometry, g.MeshLambertMaterial(color=color), path=path.append("mesh")).lower())
        commands.append(mc.SetTransform(fixed, path.append("mesh")).lower())
        paths.append(path)
    clips = {path: ma.AnimationClip(fps=fps) for path in paths}
    for k, tick in enumerate(frames):
        pin.forwardKinematics(model, data, traj.q[tick])
        pin.updateGeometryPlacements(model, data, visual, gdata)
        for path, placement in zip(paths, gdata.oMg):
            clips[path].set_property(k, "position", "vector3", placement.translation.tolist())
            quat = pin.Quaternion(placement.rotation)
            clips[path].set_property(k, "quaternion", "quaternion", [quat.x, quat.y, quat.z, quat.w])
            if k == 0:
                commands.append(mc.SetTransform(placement.homogeneous, path).lower())
    com_marker = ScenePath(("meshcat", "markers", "com"))
    zmp_marker = ScenePath(("meshcat", "markers", "zmp"))
    commands.append(mc.SetObject(g.Sphere(0.02), g.MeshLambertMaterial(color=BLUE), path=com_marker).lower())
    commands.append(mc.SetObject(g.Sphere(0.015), g.MeshLambertMaterial(color=ORANGE), path=zmp_marker).lower())
    clips[com_marker], clips[zmp_marker] = ma.AnimationClip(fps=fps), ma.AnimationClip(fps=fps)
    zmp3 = np.column_stack([verdict.zmp, np.full(len(verdict.zmp), 0.004)])
    for k, tick in enumerate(frames):
        clips[com_marker].set_property(k, "position", "vector3", traj.com[tick].tolist())
        clips[zmp_marker].set_property(k, "position", "vector3", zmp3[tick].tolist())
    animation.clips = clips
    ground_com = np.column_stack([traj.com[:, :2], np.full(len(traj.com), 0.002)])
    traces = {"com": (traj.com, BLUE), "com_ground": (ground_com, BLUE), "zmp": (zmp3, ORANGE),
              "zmp_reference": (np.column_stack([traj.zmp_ref, np.full(len(traj.zmp_ref), 0.003)]), REFERENCE)}
    for name, (points, color) in traces.items():
        commands.append(mc.SetObject(_line(points, color), path=ScenePath(("meshcat", "traces", name))).lower())
    support, start, landing = (_sole(c, oracle) for c in (np.zeros(3), *step_poses(traj.step)))
    polygons = {"single_support": (support, SUPPORT), "double_support_before": (_hull(support, start), START),
                "double_support_after": (_hull(support, landing), LANDING)}
    for name, (corners, color) in polygons.items():
        commands.append(mc.SetObject(_line(corners, color, loop=True),
                                     path=ScenePath(("meshcat", "support", name))).lower())
    worst = int(np.argmin(verdict.zmp_margin))
    if verdict.zmp_margin[worst] < 0:
        commands.append(mc.SetObject(g.Sphere(0.025), g.MeshLambertMaterial(color=RED),
                                     path=ScenePath(("meshcat", "markers", "zmp_outside"))).lower())
        commands.append(mc.SetTransform(_translation(zmp3[worst]), ScenePath(("meshcat", "markers",
                                                                                "zmp_outside"))).lower())
    commands.append(mc.SetProperty("position", [1.9, 1.5, -1.6],
                                   ScenePath(("Cameras", "default", "rotated", "<object>"))).lower())
    commands.append(mc.SetAnimation(animation, play=True, repetitions=1).lower())
    return commands


def _translation(p: np.ndarray) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, 3] = p
    return matrix


def caption(traj: StepTrajectory, verdict: StepVerdict) -> str:
    """The page's text: the step, f and its verdict, the limiting term, the closest pair and the ZMP's margin."""
    dt = traj.params.control_period
    (xs, ys, yaw_s), (xe, ye, yaw_e) = step_poses(traj.step)
    worst = int(np.argmin(verdict.zmp_margin))
    turn = f", yaw {yaw_s:.3f} -> {yaw_e:.3f} rad" if traj.step.size == 6 else ""
    lines = [f"step: swing sole ({xs:.3f}, {ys:.3f}) -> ({xe:.3f}, {ye:.3f}) m{turn}, support sole at the origin",
             f"f = {verdict.f:.4f}: {'feasible' if verdict.f > 0 else 'INFEASIBLE'}; limiting term: "
             f"{verdict.limiting}",
             f"closest pair: {verdict.collision_pair[0]} / {verdict.collision_pair[1]}, "
             f"{1000 * verdict.collision_distance:.1f} mm at t = {verdict.collision_tick * dt:.2f} s",
             f"multi-body ZMP: smallest margin to the support polygon {1000 * verdict.zmp_margin[worst]:.1f} mm at "
             f"t = {worst * dt:.2f} s" + (" (outside: red ball)" if verdict.zmp_margin[worst] < 0 else ""),
             "Open Controls > Animations: play, pause, time"]
    return "\n".join(lines)


def write_step_page(traj: StepTrajectory, path: str | Path, oracle: OracleParams, robot_name: str = "talos",
                    fps: float = 30.0) -> tuple[Path, StepVerdict]:
    """Judge ``traj`` and write its page to ``path``; returns (path, verdict). ``oracle`` without a sole patch
    takes the robot's."""
    from pipeline.oracle.feasibility import robot_oracle

    oracle = robot_oracle(oracle, robot_name)
    verdict = judge(traj, oracle, robot_name)
    commands = step_commands(traj, verdict, oracle, robot_name, fps)
    start, landing = step_poses(traj.step)
    if traj.step.size == 4:
        start, landing = start[:2], landing[:2]
    title = f"blink step {start.round(2).tolist()} -> {landing.round(2).tolist()}"
    return write_page(path, commands, title=title, caption=caption(traj, verdict)), verdict
