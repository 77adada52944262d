"""The compiled oracle against the same terms recomputed here with Pinocchio and coal directly, tick by tick.

Independent of the code under test: joint limits and velocities with numpy on q, the multi-body ZMP from
``pinocchio.rnea`` and ``pinocchio.forwardKinematics`` at every tick, the self-collision minimum by coal on every
(tick, pair) with world placements from ``pinocchio.updateGeometryPlacements``, the support polygons with scipy's
convex hull, the reach from Pinocchio's joint placements. Only the walked trajectory and the free-flyer finite
differences (tested in test_dynamics.py) are shared.
"""


import coal
import numpy as np
import pinocchio as pin
import pytest
import scipy.spatial

from benchmarks.bench_f import PRESETS
from pipeline.gait.footsteps import Phase
from pipeline.gait.walk import walk_step
from pipeline.oracle import dynamics
from pipeline.oracle.collision import default_pairs
from pipeline.oracle.feasibility import evaluate_trajectory, support_polygon_margin
from pipeline.params import TERM_NAMES, gait_params, oracle_params
from pipeline.robot.model import load_robot

T = {name: i for i, name in enumerate(TERM_NAMES)}
def preset_params(robot_name):
    """(gait, oracle) of a robot's preset (Romeo: its swing height and velocity safety), the sole patch unset."""
    preset = PRESETS[robot_name]
    return gait_params(preset), oracle_params(preset)
STEPS = [[0.0, 0.17, 0.2, 0.17], [0.0, 0.17, 0.1, -0.05], [-0.1, 0.2, 0.15, 0.3],
         [0.0, 0.17, 0.1, 0.2, 0.2, 0.35], [0.0, 0.17, 0.0, 0.0, 0.15, -0.4]]  # turning steps (#15)


def polygon_distance(points, corners):
    """Signed distance to the convex hull of corners (> 0 inside), edge by edge."""
    hull = corners[scipy.spatial.ConvexHull(corners).vertices]
    out = []
    for p in points:
        d, inside = [], True
        for a, b in zip(hull, np.roll(hull, -1, axis=0)):
            e = b - a
            t = np.clip(np.dot(p - a, e) / np.dot(e, e), 0, 1)
            d.append(np.linalg.norm(p - a - t * e))
            inside &= e[0] * (p - a)[1] - e[1] * (p - a)[0] >= 0
        out.append(min(d) if inside else -min(d))
    return np.array(out)


def independent_margins(robot, traj, oracle, robot_name="talos"):
    model, data = robot.model, robot.model.createData()
    q, dt = traj.q, traj.params.control_period
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    margins = {"joint_position": np.minimum(q[:, 7:] - lo, hi - q[:, 7:]).min()}
    qdot = np.gradient(q[:, 7:], dt, axis=0)
    margins["joint_velocity"] = (model.velocityLimit[6:] - np.abs(qdot)).min()

    v, a = dynamics.finite_difference_derivatives(q, dt)
    zmp = np.empty((q.shape[0], 2))
    for k in range(q.shape[0]):
        tau = pin.rnea(model, data, q[k], v[k], a[k])
        pin.forwardKinematics(model, data, q[k])
        world = data.oMi[1].act(pin.Force(tau[:6]))  # base wrench moved to the world origin
        zmp[k] = (-world.angular[1] / world.linear[2], world.angular[0] / world.linear[2])

    def corners(pose):
        """A sole's corners at pose (x, y, yaw), turned as complex numbers."""
        (x0, x1), (y0, y1) = oracle.sole_x or robot.sole_x, oracle.sole_y or robot.sole_y
        local = np.array([x0 + 1j * y0, x1 + 1j * y0, x1 + 1j * y1, x0 + 1j * y1]) * np.exp(1j * pose[2])
        return np.column_stack([local.real + pose[0], local.imag + pose[1]])

    step = traj.step
    start, end = ((step[0], step[1], 0.0), (step[2], step[3], 0.0)) if step.size == 4 else (step[:3], step[3:])
    support = np.empty(q.shape[0])
    for mask, pts in ((traj.phase <= Phase.TRANSFER_IN, np.vstack([corners([0, 0, 0]), corners(start)])),
                      (traj.phase == Phase.SWING, corners([0, 0, 0])),
                      (traj.phase >= Phase.TRANSFER_OUT, np.vstack([corners([0, 0, 0]), corners(end)]))):
        support[mask] = polygon_distance(zmp[mask], pts)
    margins["zmp_support"] = support.min()
    margins["zmp_support_per_tick"] = support  # every phase's polygon, the turned ones of double support included
    deviation = np.linalg.norm(zmp - traj.zmp_ref, axis=1)
    margins["zmp_max_deviation"] = oracle.zmp_max_deviation - deviation.max()
    margins["zmp_rms_deviation"] = oracle.zmp_rms_deviation - np.sqrt(np.mean(deviation**2))

    geom = robot.collision_model
    geom_data = pin.GeometryData(geom)
    ids = [(geom.getGeometryId(x), geom.getGeometryId(y)) for x, y in default_pairs(robot_name)]
    hulls = {}
    for i in {i for pair in ids for i in pair}:
        mesh = geom.geometryObjects[i].geometry
        mesh.buildConvexRepresentation(False)
        verts = np.array(mesh.vertices())
        if scipy.spatial.ConvexHull(verts).vertices.size < np.unique(verts, axis=0).shape[0]:
            mesh.buildConvexHull(True, "Qt")  # a non-convex mesh: its hull (coal's search needs convex vertex sets)
        hulls[i] = mesh.convex
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    best = np.inf
    for k in range(q.shape[0]):
        pin.updateGeometryPlacements(model, data, geom, geom_data, q[k])
        for i, j in ids:
            ti = coal.Transform3s(geom_data.oMg[i].rotation, geom_data.oMg[i].translation)
            tj = coal.Transform3s(geom_data.oMg[j].rotation, geom_data.oMg[j].translation)
            best = min(best, coal.distance(hulls[i], ti, hulls[j], tj, request, coal.DistanceResult()))
    margins["collision"] = best

    reach = np.inf
    for side in ("left", "right"):
        legs = robot.description.left_leg if side == "left" else robot.description.right_leg
        hip, knee, ankle = (model.getJointId(legs[i]) for i in (0, 3, 4))
        leg = robot.left if side == "left" else robot.right
        if not leg.closed_form:  # no hip centre: the knee angle's triangle, thigh and shank at zero angles
            zero = q[0].copy()
            zero[leg.q_index] = 0.0
            pin.forwardKinematics(model, data, zero)
            a = np.linalg.norm(data.oMi[knee].translation - data.oMi[hip].translation)
            b = np.linalg.norm(data.oMi[ankle].translation - data.oMi[knee].translation)
            d = np.sqrt(a * a + b * b + 2 * a * b * np.cos(q[:, model.joints[knee].idx_q]))
            reach = min(reach, (a + b - d).min(), (d - abs(a - b)).min())
            continue
        for k in range(q.shape[0]):
            pin.forwardKinematics(model, data, q[k])
            thigh = np.linalg.norm(data.oMi[knee].translation - data.oMi[hip].translation)
            shank = np.linalg.norm(data.oMi[ankle].translation - data.oMi[knee].translation)
            dist = np.linalg.norm(data.oMi[ankle].translation - data.oMi[hip].translation)
            reach = min(reach, thigh + shank - dist, dist - abs(thigh - shank))
    margins["reach"] = reach
    return margins


ROMEO_STEPS = [[0.0, 0.192, 0.15, 0.192], [0.0, 0.192, 0.05, 0.05], [0.0, 0.192, 0.1, 0.0, 0.25, 0.2]]


G1_STEPS = [[0.0, 0.18, 0.15, 0.18], [0.0, 0.18, -0.1, 0.25]]


@pytest.mark.parametrize("robot_name, step", [("talos", s) for s in STEPS] + [("romeo", s) for s in ROMEO_STEPS]
                         + [("g1", s) for s in G1_STEPS])
def test_terms_equal_an_independent_computation(robot_name, step):
    robot = load_robot(robot_name)
    gait, oracle = preset_params(robot_name)
    traj = walk_step(step, gait, robot_name)
    assert traj.ik_converged
    margins, _, _ = evaluate_trajectory(traj, oracle, robot_name)
    expected = independent_margins(robot, traj, oracle, robot_name)
    # the support margin at every tick (not only the worst one, often in single support): the turned polygons of
    # double support are checked too
    v, a = dynamics.finite_difference_derivatives(traj.q, traj.params.control_period)
    zmp, _ = dynamics.multibody_zmp(robot.model, traj.q, v, a)
    np.testing.assert_allclose(support_polygon_margin(traj, zmp, oracle, robot_name),
                               expected.pop("zmp_support_per_tick"), atol=1e-9)
    for name, value in expected.items():
        # collision: the trajectory search is exact to its tolerance
        tol = oracle.collision_tolerance if name == "collision" else 1e-9
        assert margins[T[name]] == pytest.approx(value, abs=tol), name
