"""The robot model: built from a robot description (:mod:`pipeline.robot.description`), upper body locked.

Every joint but the free flyer and the twelve leg joints of the description is locked in the reference posture
with ``pinocchio.buildReducedModel``, so masses, inertias and the CoM are the real robot's (Talos: 90.27 kg),
while the unknowns are the free flyer (the waist) and the 12 leg joints: nq = 19, nv = 18.

World frame convention of the whole project: the right (support) sole frame at rest is the world origin, z up.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from pipeline.robot.description import (
    TALOS_LEG_LENGTH,
    TALOS_STEP_BOX,
    RobotDescription,
    description_path,
    read_description,
)
from pipeline.robot.leg_numeric import KNEE
from pipeline.robot.leg_numeric import VERSION as LEG_NUMERIC_VERSION

LEG_AXES = ("z", "x", "y", "y", "y", "x")  # hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll
POSTURE_TOLERANCE = 1e-9
"""m, how close a solved reference posture puts the CoM over the mid-feet point (x and y)."""
FLAT_HEIGHT, FLAT_TILT = 1e-3, 0.01
"""m and rad: the soles of a reference posture are flat on one plane to these (Talos's q0: 0 m and 1.7 mrad)."""


@dataclass(frozen=True)
class LegGeometry:
    """One leg (all in metres, in the base frame with the base upright).

    ``closed_form``: the three hip axes meet at ``hip``, the two ankle axes at the ankle point, the sole frame is
    ``ankle_to_sole`` below the ankle point and parallel to the last link: the closed-form IK applies. Otherwise
    (``ik_note`` says why) the numeric IK of :mod:`pipeline.robot.leg_numeric` walks the chain; ``hip`` is then the
    first joint's origin and ``thigh``, ``shank``, ``ankle_to_sole`` the distances between the first, fourth and fifth
    joint origins and the sole at zero angles (the oracle's reach margin takes thigh and shank with the knee angle).
    """

    hip: np.ndarray  # (3,) hip centre in the base frame, m
    thigh: float  # hip centre to knee axis, m
    shank: float  # knee axis to ankle centre, m
    ankle_to_sole: float  # ankle centre to sole frame, m
    q_index: np.ndarray  # (6,) indices of the leg joints in the configuration vector q
    chain_rot: np.ndarray  # (6, 3, 3) joint placement rotations, each in its parent's frame (the base for the first)
    chain_pos: np.ndarray  # (6, 3) joint placement translations, m
    axes: np.ndarray  # (6,) joint axes, 0 x, 1 y, 2 z, in the joint frames
    tip_rot: np.ndarray  # (3, 3) sole frame in the last joint's frame
    tip_pos: np.ndarray  # (3,) m
    joint_ids: np.ndarray | None = None  # (6,) Pinocchio joint ids of the leg joints
    closed_form: bool = True
    ik_note: str = ""

    @property
    def length(self) -> float:
        """m, hip centre to sole with the leg straight."""
        return self.thigh + self.shank + self.ankle_to_sole


@dataclass(frozen=True)
class RobotModel:
    """A loaded robot with everything the gait generator and the oracle need; built once per process.

    Attributes:
        name: robot name (the description's).
        description: the description it was built from.
        model: reduced Pinocchio model (nq = 19, nv = 18).
        collision_model: the matching reduced Pinocchio ``GeometryModel``.
        q_ref: (nq,) reference configuration (reduced), base at its reference height.
        left, right: the legs' geometry (closed-form or numeric IK).
        left_sole_frame, right_sole_frame: frame ids of the sole frames.
        mass: total mass, kg.
        com_height: CoM height above the soles in ``q_ref``, m.
        base_to_com: (3,) CoM minus base position in ``q_ref``, m (the waist-CoM offset).
        feet_width: lateral distance between the two sole frames in ``q_ref``, m.
        sole_x, sole_y: the sole contact rectangle in the sole frame, m.
        step_box: ((4,), (4,)) lower and upper corner of the sampling box (x_s, y_s, x_e, y_e), m.
        source: where the model came from (``example-robot-data talos`` or the URDF path).
        urdf_sha256: SHA-256 of the URDF file's bytes.
        description_sha256: SHA-256 of the description file's bytes, the URDF's hash and the SRDF's bytes: what
            a samples file records, so that an edited description is never mixed into an earlier run.
    """

    name: str
    description: RobotDescription
    model: pin.Model
    collision_model: pin.GeometryModel
    q_ref: np.ndarray
    left: LegGeometry
    right: LegGeometry
    left_sole_frame: int
    right_sole_frame: int
    mass: float
    com_height: float
    base_to_com: np.ndarray
    feet_width: float
    sole_x: tuple[float, float]
    sole_y: tuple[float, float]
    step_box: tuple[tuple[float, ...], tuple[float, ...]]
    source: str
    urdf_sha256: str
    description_sha256: str

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def leg_ik(self) -> str:
        """Which leg IK walks this robot: ``'closed-form'``, or ``'numeric-<VERSION>'`` (the numeric IK's
        :data:`pipeline.robot.leg_numeric.VERSION`, part of every samples file's identity: its f depends on it)."""
        if self.left.closed_form and self.right.closed_form:
            return "closed-form"
        return f"numeric-{LEG_NUMERIC_VERSION}"

    def reference_configuration(self) -> np.ndarray:
        """(nq,) copy of the reference posture, base placed so the right sole frame is at the world origin."""
        q = self.q_ref.copy()
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        q[:3] -= data.oMf[self.right_sole_frame].translation
        return q

    def card(self) -> dict:
        """The robot's entry of a model card: name, source, URDF and description hashes, leg IK, mass, CoM height."""
        return {"name": self.name, "source": self.source, "urdf_sha256": self.urdf_sha256,
                "description_sha256": self.description_sha256, "leg_ik": self.leg_ik, "mass_kg": round(self.mass, 4),
                "com_height_m": round(self.com_height, 4)}


@dataclass(frozen=True)
class _FullModel:
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel
    q0: np.ndarray
    urdf: Path
    source: str


def _load_full(d: RobotDescription) -> _FullModel:
    """The description's unreduced model, its geometry models and reference posture, with a free flyer."""
    if d.source.example_robot_data is not None:
        from example_robot_data import robots_loader  # heavy import, only when a robot is really needed

        loader_cls = robots_loader.ROBOTS.get(d.source.example_robot_data)
        if loader_cls is None:
            raise ValueError(f"{d.path}: source.example_robot_data: example-robot-data has no robot "
                             f"{d.source.example_robot_data!r}")
        if d.reference_posture.state is not None:
            raise ValueError(f"{d.path}: reference_posture.state is for a URDF source with an SRDF (example-robot-data "
                             "robots come in their own reference posture)")
        loader = loader_cls()
        r = loader.robot
        return _FullModel(r.model, r.collision_model, r.visual_model, np.asarray(r.q0, dtype=np.float64),
                          Path(loader.df_path), f"example-robot-data {d.source.example_robot_data}")
    dirs = [str(p) for p in d.source.package_dirs]
    try:
        model, collision, visual = pin.buildModelsFromUrdf(str(d.source.urdf), dirs, pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as exc:
        raise ValueError(f"{d.path}: source.urdf: Pinocchio cannot load {d.source.urdf}: "
                         f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    q0 = pin.neutral(model)
    states: dict[str, np.ndarray] = {}
    if d.source.srdf is not None:
        try:
            pin.loadReferenceConfigurations(model, str(d.source.srdf), False)
        except (RuntimeError, ValueError) as exc:
            raise ValueError(f"{d.path}: source.srdf: Pinocchio cannot read {d.source.srdf}: "
                             f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
        states = {e.key(): np.asarray(e.data(), dtype=np.float64) for e in model.referenceConfigurations}
    state = d.reference_posture.state or ("half_sitting" if "half_sitting" in states else None)
    if state is not None:
        if state not in states:
            raise ValueError(f"{d.path}: reference_posture.state: the SRDF has no state {state!r} "
                             f"(it has {', '.join(states) or 'none'})")
        q0 = states[state]
    elif d.reference_posture.kind == "model":
        raise ValueError(f"{d.path}: reference_posture: kind model needs a posture from the SRDF (source.srdf with "
                         "a half_sitting state, or reference_posture.state); else use kind: solved")
    return _FullModel(model, collision, visual, q0, Path(d.source.urdf), str(d.source.urdf))


def _joint_id(model: pin.Model, name: str, field: str) -> int:
    if not model.existJointName(name):
        raise ValueError(f"{field}: the model has no joint {name!r}")
    return model.getJointId(name)


def _add_sole_frames(model: pin.Model, d: RobotDescription) -> None:
    """Add ``<side>_sole_blink`` frames where a sole is an ankle frame plus an offset (in place)."""
    for side, sole in (("left", d.left_sole), ("right", d.right_sole)):
        if not model.existFrame(sole.frame):
            raise ValueError(f"{d.path}: soles.{side}: the model has no frame {sole.frame!r}")
        if any(sole.offset):
            parent = model.frames[model.getFrameId(sole.frame)]
            placement = parent.placement * pin.SE3(np.eye(3), np.array(sole.offset))
            model.addFrame(pin.Frame(f"{side}_sole_blink", parent.parentJoint, model.getFrameId(sole.frame),
                                     placement, pin.FrameType.OP_FRAME))


def _add_collision_boxes(model: pin.Model, geometry: pin.GeometryModel, d: RobotDescription) -> None:
    """Add the description's boxes to ``geometry`` (in place), each as the convex mesh of its 8 corners, so the
    collision checker treats it like any link mesh."""
    import coal

    for box in d.collision.boxes:
        if not model.existFrame(box.frame):
            raise ValueError(f"{d.path}: collision.boxes.{box.name}.frame: the model has no frame {box.frame!r}")
        if geometry.existGeometryName(box.name):
            raise ValueError(f"{d.path}: collision.boxes.{box.name}: the model already has a collision geometry of "
                             "that name")
        half = 0.5 * np.array(box.size)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half + box.center
        faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6), (0, 2, 6),
                 (0, 6, 4), (1, 5, 7), (1, 7, 3)]
        mesh = coal.BVHModelOBBRSS()
        mesh.beginModel(12, 8)
        mesh.addVertices(corners)
        mesh.addTriangles(np.array(faces, dtype=np.int64))
        mesh.endModel()
        frame = model.frames[model.getFrameId(box.frame)]
        geometry.addGeometryObject(pin.GeometryObject(box.name, frame.parentJoint, model.getFrameId(box.frame),
                                                      frame.placement, mesh))


def _sole_frame_name(d: RobotDescription, side: str) -> str:
    sole = d.left_sole if side == "left" else d.right_sole
    return f"{side}_sole_blink" if any(sole.offset) else sole.frame


_AXIS = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def _leg_geometry(model: pin.Model, joints: tuple[str, ...], sole_frame: str, side: str) -> LegGeometry:
    """The leg's chain, closed-form where its layout allows it; ``ValueError`` for a leg that is no chain of six
    revolute joints from the base to the sole."""
    field = f"legs.{side}"
    ids = [_joint_id(model, name, f"{field}[{i}]") for i, name in enumerate(joints)]
    for i, j in enumerate(ids):
        kind = model.joints[j].shortname()
        if kind not in _AXIS:
            raise ValueError(f"{field}[{i}]: joint {model.names[j]} is {kind}; a leg joint turns about its x, y or z "
                             "axis")
    if model.parents[ids[0]] != 1 or model.joints[1].shortname() != "JointModelFreeFlyer":
        raise ValueError(f"{field}[0]: the legs must hang from the free-flyer (base) joint")
    for i in range(1, 6):
        if model.parents[ids[i]] != ids[i - 1]:
            raise ValueError(f"{field}[{i}]: joint {model.names[ids[i]]} is not the child of {model.names[ids[i-1]]}")
    sole = model.frames[model.getFrameId(sole_frame)]
    if sole.parentJoint != ids[5]:
        raise ValueError(f"soles.{side}: {sole_frame} must be on the last leg joint {model.names[ids[5]]}")
    place = [model.jointPlacements[j] for j in ids]
    chain = dict(
        q_index=np.array([model.joints[j].idx_q for j in ids]), joint_ids=np.array(ids, dtype=np.int64),
        chain_rot=np.array([p.rotation for p in place]), chain_pos=np.array([p.translation for p in place]),
        axes=np.array([_AXIS[model.joints[j].shortname()] for j in ids], dtype=np.int64),
        tip_rot=sole.placement.rotation.copy(), tip_pos=sole.placement.translation.copy(),
    )
    off = [p.translation for p in place]
    note = _closed_form_failure(model, ids, place, sole)
    if not note:
        return LegGeometry(hip=off[0].copy(), thigh=float(-off[3][2]), shank=float(-off[4][2]),
                           ankle_to_sole=float(-sole.placement.translation[2]), **chain)
    origins, tip = _zero_pose(chain["chain_rot"], chain["chain_pos"], chain["tip_pos"])
    return LegGeometry(hip=origins[0].copy(), thigh=float(np.linalg.norm(origins[3] - origins[0])),
                       shank=float(np.linalg.norm(origins[4] - origins[3])),
                       ankle_to_sole=float(np.linalg.norm(tip - origins[4])), closed_form=False, ik_note=note, **chain)


def _closed_form_failure(model: pin.Model, ids: list[int], place: list, sole) -> str:
    """Why the closed-form leg IK does not apply to this chain ('' if it does)."""
    for i, (j, axis) in enumerate(zip(ids, LEG_AXES)):
        if model.joints[j].shortname() != f"JointModelR{axis.upper()}":
            return f"joint {i} ({model.names[j]}) does not turn about {axis} (yaw-roll-pitch, knee, pitch-roll)"
    for i, p in enumerate(place):
        if not np.allclose(p.rotation, np.eye(3)):
            return f"the frame of {model.names[ids[i]]} is not parallel to the base"
    off = [p.translation for p in place]
    if not (np.allclose(off[1], 0) and np.allclose(off[2], 0) and np.allclose(off[5], 0)):
        return "the hip axes or the ankle axes do not meet in a point"
    if not (np.allclose(off[3][:2], 0) and np.allclose(off[4][:2], 0)):
        return "the knee or the ankle is not straight below the hip"
    if not np.allclose(sole.placement.rotation, np.eye(3)) or not np.allclose(sole.placement.translation[:2], 0):
        return "the sole is not straight below the ankle, parallel to it"
    return ""


def _solved_posture(model: pin.Model, q: np.ndarray, left: LegGeometry, right: LegGeometry, knee: float,
                    where: str) -> np.ndarray:
    """``q`` with the legs bent by ``knee`` rad, soles flat under the hips (where the straight legs put them, for a
    leg outside the closed form), base upright and the CoM over the mid-feet point (to :data:`POSTURE_TOLERANCE`)."""
    from pipeline.robot import kinematics  # kinematics imports LegGeometry from here

    closed = left.closed_form and right.closed_form
    a, b = left.thigh, left.shank
    reach = np.sqrt(a * a + b * b + 2 * a * b * np.cos(knee))  # hip-ankle distance with the knee bent by knee
    q = q.copy()
    if not closed:  # the numeric IK's first guess: knee bent, the pitch joints before and after it share the bend
        for leg in (left, right):
            pitch = [i for i in range(6) if leg.axes[i] == 1 and i != KNEE]
            q[leg.q_index] = 0.0
            q[leg.q_index[KNEE]] = knee
            for i in pitch:
                q[leg.q_index[i]] = -0.5 * knee
    solver = kinematics.LegSolver(model, left, right, q)
    flat = np.eye(3)[None]
    soles = [np.array([[0.0, leg.hip[1], 0.0]]) if leg.closed_form else _straight_sole(leg) for leg in (left, right)]
    mid_feet = 0.5 * (soles[0][0, :2] + soles[1][0, :2])
    base_xy, com_off = np.zeros(2), np.full(2, np.inf)

    def solve(base_z: float):
        return solver.solve(np.array([[*base_xy, base_z]]), flat, soles[0], flat, soles[1], flat)

    for _ in range(50):
        if closed:
            dx = base_xy[0] + left.hip[0]
            if abs(dx) >= reach:
                raise ValueError(f"{where}: knees bent by {knee} rad leave the hips too low to put the CoM over the "
                                 "feet")
            sol = solve(left.ankle_to_sole + np.sqrt(reach * reach - dx * dx) - left.hip[2])
        else:  # the base height that bends the left knee by `knee`: bisection (lower base, more bend)
            low, high = 0.5 * _straight_height(left), _straight_height(left)
            for _ in range(60):
                mid = 0.5 * (low + high)
                sol = solve(mid)
                bend = solver.configurations()[0, left.q_index[KNEE]]
                if sol.overreach.max() > 0 or bend <= knee:  # out of reach or not bent enough: lower the base
                    high = mid
                else:
                    low = mid
            sol = solve(0.5 * (low + high))
        if sol.overreach.max() > 1e-12:
            raise ValueError(f"{where}: the solved reference posture is out of the legs' reach")
        com_off = sol.com[0, :2] - mid_feet
        if np.abs(com_off).max() <= POSTURE_TOLERANCE:
            break
        base_xy -= np.where(np.abs(com_off) > POSTURE_TOLERANCE, com_off, 0.0)  # the CoM follows the base (gain ~1)
    else:
        raise ValueError(f"{where}: the CoM could not be put over the feet ({np.abs(com_off).max():.2e} m left)")
    out = solver.configurations()[0].copy()
    for leg in (left, right):
        lo, hi = model.lowerPositionLimit[leg.q_index], model.upperPositionLimit[leg.q_index]
        bad = np.flatnonzero((out[leg.q_index] < lo) | (out[leg.q_index] > hi))
        if bad.size:
            j = model.names[[i for i in range(1, model.njoints) if model.joints[i].idx_q == leg.q_index[bad[0]]][0]]
            raise ValueError(f"{where}: the solved reference posture puts {j} at {out[leg.q_index[bad[0]]]:.3f} rad, "
                             "outside its limits")
    return out


def _zero_pose(chain_rot: np.ndarray, chain_pos: np.ndarray, tip_pos: np.ndarray) -> tuple[list, np.ndarray]:
    """The joint origins (6 of (3,)) and the sole position (3,), m, in the base frame with every angle zero."""
    origins, pos, rot = [], np.zeros(3), np.eye(3)
    for r, t in zip(chain_rot, chain_pos):
        pos, rot = pos + rot @ t, rot @ r
        origins.append(pos)
    return origins, pos + rot @ tip_pos


def _straight_tip(leg: LegGeometry) -> np.ndarray:
    """(3,) the sole's position, m, in the base frame with the leg straight (zero angles)."""
    return _zero_pose(leg.chain_rot, leg.chain_pos, leg.tip_pos)[1]


def _straight_sole(leg: LegGeometry) -> np.ndarray:
    """(1, 3) where the straight leg puts its sole, on the ground plane (z = 0), base frame."""
    tip = _straight_tip(leg)
    return np.array([[tip[0], tip[1], 0.0]])


def _straight_height(leg: LegGeometry) -> float:
    """m, the base's height above the sole with the leg straight (zero angles)."""
    return float(-_straight_tip(leg)[2])


def _sole_patch_from_mesh(model: pin.Model, geometry: pin.GeometryModel, q: np.ndarray, sole_frame: int,
                          name: str, height: float, where: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """The rectangle, in the sole frame, around the vertices of collision geometry ``name`` that lie within
    ``height`` m of its lowest vertex (its footprint), made symmetric in y by keeping the narrower side: both soles
    share one rectangle, so a footprint wider outside than inside (Romeo's) gives up its outer part (conservative:
    a smaller support polygon)."""
    if not geometry.existGeometryName(name):
        raise ValueError(f"{where}: the model has no collision geometry {name!r}")
    obj = geometry.geometryObjects[geometry.getGeometryId(name)]
    verts = np.array(obj.geometry.vertices())
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    to_sole = data.oMf[sole_frame].actInv(data.oMi[obj.parentJoint] * obj.placement)
    local = verts @ to_sole.rotation.T + to_sole.translation
    low = local[local[:, 2] <= local[:, 2].min() + height]
    x, y = (float(low[:, 0].min()), float(low[:, 0].max())), (float(low[:, 1].min()), float(low[:, 1].max()))
    if not (x[0] < 0 < x[1] and y[0] < 0 < y[1]):
        raise ValueError(f"{where}: the footprint of {name} does not surround the sole frame (x {x}, y {y} m)")
    half = min(-y[0], y[1])
    return x, (-half, half)


def _check_collision_sides(model: pin.Model, geometry: pin.GeometryModel, d: RobotDescription, left: LegGeometry,
                           right: LegGeometry) -> None:
    """Each geometry of ``collision.left_leg`` / ``right_leg`` must hang from that leg (a right link among the left
    ones would pair with itself and make every step collide)."""
    for side, names, leg in (("left", d.collision.left_leg, left), ("right", d.collision.right_leg, right)):
        joints = set(int(j) for j in leg.joint_ids)
        for i, name in enumerate(names):
            parent = geometry.geometryObjects[geometry.getGeometryId(name)].parentJoint
            if parent not in joints:
                raise ValueError(f"{d.path}: collision.{side}_leg[{i}]: {name} hangs from {model.names[parent]}, "
                                 f"not from a joint of the {side} leg")


def _locked_joints(model: pin.Model, legs: tuple[str, ...]) -> list[int]:
    """The joints locked at the reference posture: all but the free flyer and the leg joints."""
    return [j for j in range(2, model.njoints) if model.names[j] not in legs]


def _reduced_q(full: pin.Model, reduced: pin.Model, q_full: np.ndarray) -> np.ndarray:
    """The entries of ``q_full`` of the joints kept in ``reduced``."""
    q = np.zeros(reduced.nq)
    for j in range(1, reduced.njoints):
        jf = full.getJointId(reduced.names[j])
        nq_j = reduced.joints[j].nq
        q[reduced.joints[j].idx_q : reduced.joints[j].idx_q + nq_j] = q_full[
            full.joints[jf].idx_q : full.joints[jf].idx_q + nq_j
        ]
    return q


def load_robot(name: str = "talos") -> RobotModel:
    """The robot of a shipped description (``'talos'``, ``'romeo'``, ``'g1'``) or of a description file, upper body
    locked at the reference posture; cached per process. Legs in the closed form's layout (concurrent hip
    yaw-roll-pitch axes, knee pitch, concurrent ankle pitch-roll axes, sole straight below the ankle) take it, others
    the numeric IK (``LegGeometry.ik_note`` says why).

    Raises ``ValueError`` (one line naming the description's field) for an unknown robot, a description whose names
    are not in the model, a leg that is no chain of six revolute x/y/z joints from the base, or a reference posture
    that cannot be made. A description file edited since it was loaded is loaded again.
    """
    stat = description_path(name).stat()
    return _load_robot(name, (stat.st_mtime_ns, stat.st_size))


@functools.lru_cache(maxsize=8)
def _load_robot(name: str, version: tuple[int, int]) -> RobotModel:
    """:func:`load_robot` of ``name`` whose description file has ``version`` (mtime, size)."""
    d = read_description(name)
    full = _load_full(d)
    fmodel = full.model
    if fmodel.joints[1].shortname() != "JointModelFreeFlyer":
        raise ValueError(f"{d.path}: source: the model's first joint must be a free flyer")
    legs = (*d.left_leg, *d.right_leg)
    for side, joints in (("left", d.left_leg), ("right", d.right_leg)):
        for i, joint in enumerate(joints):
            _joint_id(fmodel, joint, f"{d.path}: legs.{side}[{i}]")
    _add_sole_frames(fmodel, d)
    _add_collision_boxes(fmodel, full.collision_model, d)
    for geom in {n for pair in d.collision.pairs() for n in pair} | (
            {d.sole_patch.from_mesh} if d.sole_patch.from_mesh else set()):
        if not full.collision_model.existGeometryName(geom):
            raise ValueError(f"{d.path}: collision: the model has no collision geometry {geom!r}")
    model, (collision_model,) = pin.buildReducedModel(fmodel, [full.collision_model], _locked_joints(fmodel, legs),
                                                      full.q0)
    q_ref = _reduced_q(fmodel, model, full.q0)
    lf, rf = (model.getFrameId(_sole_frame_name(d, s)) for s in ("left", "right"))
    try:
        left = _leg_geometry(model, d.left_leg, _sole_frame_name(d, "left"), "left")
        right = _leg_geometry(model, d.right_leg, _sole_frame_name(d, "right"), "right")
    except ValueError as exc:
        raise ValueError(f"{d.path}: {exc}") from None
    _check_collision_sides(model, collision_model, d, left, right)
    if d.reference_posture.kind == "solved":
        q_ref = _solved_posture(model, q_ref, left, right, d.reference_posture.knee, f"{d.path}: reference_posture")
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_ref)
    com = pin.centerOfMass(model, data, q_ref)
    lz, rz = data.oMf[lf].translation[2], data.oMf[rf].translation[2]
    tilt = max(float(np.linalg.norm(pin.log3(data.oMf[f].rotation))) for f in (lf, rf))
    if abs(lz - rz) > FLAT_HEIGHT or tilt > FLAT_TILT:
        raise ValueError(f"{d.path}: reference_posture: the soles are not flat on one plane in the reference "
                         "posture (use kind: solved)")
    if d.sole_patch.from_mesh:
        sole_x, sole_y = _sole_patch_from_mesh(model, collision_model, q_ref, lf, d.sole_patch.from_mesh,
                                               d.sole_patch.mesh_height, f"{d.path}: sole_patch.from_mesh")
    else:
        sole_x, sole_y = d.sole_patch.x, d.sole_patch.y
    urdf_sha256 = hashlib.sha256(full.urdf.read_bytes()).hexdigest()
    if d.step_box is not None:
        box = d.step_box
    else:
        scale = left.length / TALOS_LEG_LENGTH
        box = tuple(tuple(round(v * scale, 3) for v in corner) for corner in TALOS_STEP_BOX)
    return RobotModel(
        name=d.name,
        description=d,
        model=model,
        collision_model=collision_model,
        q_ref=q_ref,
        left=left,
        right=right,
        left_sole_frame=lf,
        right_sole_frame=rf,
        mass=float(sum(inertia.mass for inertia in model.inertias)),
        com_height=float(com[2] - 0.5 * (lz + rz)),
        base_to_com=com - q_ref[:3],
        feet_width=float(data.oMf[lf].translation[1] - data.oMf[rf].translation[1]),
        sole_x=sole_x,
        sole_y=sole_y,
        step_box=box,
        source=full.source,
        urdf_sha256=urdf_sha256,
        description_sha256=hashlib.sha256(b"".join((
            d.path.read_bytes(), urdf_sha256.encode(),
            d.source.srdf.read_bytes() if d.source.srdf is not None else b""))).hexdigest(),
    )


@functools.lru_cache(maxsize=2)
def load_visual_model(name: str = "talos") -> pin.GeometryModel:
    """The robot's visual meshes attached to the reduced model of :func:`load_robot` (same joints, same order), for
    the viewer; ``ValueError`` for an unknown robot."""
    robot = load_robot(name)
    d = robot.description
    full = _load_full(d)
    _add_sole_frames(full.model, d)
    model, (visual_model,) = pin.buildReducedModel(full.model, [full.visual_model],
                                                   _locked_joints(full.model, (*d.left_leg, *d.right_leg)), full.q0)
    if list(model.names) != list(robot.model.names):
        raise ValueError(f"{name}: the visual model's joints differ from the robot model's")
    return visual_model


def configuration_names(model: pin.Model) -> list[str]:
    """Names of the entries of q, in order: base x y z (m), base quaternion x y z w, then one per joint (rad)."""
    names: list[str] = []
    for j in range(1, model.njoints):
        if model.joints[j].shortname() == "JointModelFreeFlyer":
            names += [f"{model.names[j]}_{c}" for c in ("x", "y", "z", "qx", "qy", "qz", "qw")]
        else:
            names.append(model.names[j])
    return names
