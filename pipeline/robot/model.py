"""The robot model: full Talos from example-robot-data, upper body locked, 12 leg joints + free flyer free.

The upper body (torso, arms, head, grippers) is locked in the reference posture ``q0`` with
``pinocchio.buildReducedModel``, so masses, inertias and the CoM are the real robot's (90.27 kg), while the
unknowns are the free flyer (base_link = waist) and the 12 ``leg_*`` joints: nq = 19, nv = 18.

World frame convention of the whole project: the right (support) sole frame at rest is the world origin, z up.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

SUPPORTED_ROBOTS = ("talos",)
LEG_AXES = ("z", "x", "y", "y", "y", "x")  # hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll


@dataclass(frozen=True)
class LegGeometry:
    """Closed-form-IK description of one leg (all in metres, in the base frame with the base upright).

    The three hip axes meet at ``hip``; the two ankle axes meet at the ankle point; the sole frame is
    ``ankle_to_sole`` below the ankle point and parallel to the last link.
    """

    hip: np.ndarray  # (3,) hip centre in the base frame, m
    thigh: float  # hip centre to knee axis, m
    shank: float  # knee axis to ankle centre, m
    ankle_to_sole: float  # ankle centre to sole frame, m
    q_index: np.ndarray  # (6,) indices of the leg joints in the configuration vector q


@dataclass(frozen=True)
class RobotModel:
    """A loaded robot with everything the gait generator needs; built once per process.

    Attributes:
        name: robot name as given to example-robot-data.
        model: reduced Pinocchio model (nq = 19, nv = 18 for Talos).
        collision_model: the matching reduced Pinocchio ``GeometryModel`` (all SRDF pairs as loaded).
        q_ref: (nq,) reference configuration (``q0`` of example-robot-data, reduced), base at its q0 height.
        left, right: leg geometry for the closed-form IK.
        left_sole_frame, right_sole_frame: frame ids of ``left_sole_link`` and ``right_sole_link``.
        mass: total mass, kg.
        com_height: CoM height above the soles in ``q_ref``, m.
        base_to_com: (3,) CoM minus base position in ``q_ref``, m (the waist-CoM offset).
        feet_width: lateral distance between the two sole frames in ``q_ref``, m.
    """

    name: str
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

    @property
    def nq(self) -> int:
        return self.model.nq

    def reference_configuration(self) -> np.ndarray:
        """(nq,) copy of the reference posture, base placed so the right sole frame is at the world origin."""
        q = self.q_ref.copy()
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        q[:3] -= data.oMf[self.right_sole_frame].translation
        return q


def _leg_geometry(model: pin.Model, side: str) -> LegGeometry:
    ids = [model.getJointId(f"leg_{side}_{i}_joint") for i in range(1, 7)]
    if any(j >= model.njoints for j in ids):
        raise ValueError(f"robot model has no leg_{side}_1..6 joints")
    for j, axis in zip(ids, LEG_AXES):
        kind = model.joints[j].shortname()
        if kind != f"JointModelR{axis.upper()}":
            raise ValueError(
                f"leg_{side} joint {model.names[j]} is {kind}; the closed-form leg IK needs R{axis.upper()}"
            )
    place = [model.jointPlacements[j] for j in ids]
    for p in place:
        if not np.allclose(p.rotation, np.eye(3)):
            raise ValueError("the closed-form leg IK needs leg joint frames parallel to the base frame")
    off = [p.translation for p in place]
    if not (np.allclose(off[1], 0) and np.allclose(off[2], 0) and np.allclose(off[5], 0)):
        raise ValueError("the closed-form leg IK needs concurrent hip axes and concurrent ankle axes")
    if not (np.allclose(off[3][:2], 0) and np.allclose(off[4][:2], 0)):
        raise ValueError("the closed-form leg IK needs knee and ankle straight below the hip")
    if model.parents[ids[0]] != 1:
        raise ValueError("the legs must hang from the free-flyer (base) joint")
    sole = model.frames[model.getFrameId(f"{side}_sole_link")]
    if sole.parentJoint != ids[5] or not np.allclose(sole.placement.rotation, np.eye(3)) or not np.allclose(
        sole.placement.translation[:2], 0
    ):
        raise ValueError(f"{side}_sole_link must be straight below the {side} ankle")
    return LegGeometry(
        hip=off[0].copy(),
        thigh=float(-off[3][2]),
        shank=float(-off[4][2]),
        ankle_to_sole=float(-sole.placement.translation[2]),
        q_index=np.array([model.joints[j].idx_q for j in ids]),
    )


@functools.lru_cache(maxsize=4)
def load_robot(name: str = "talos") -> RobotModel:
    """Load ``name`` from example-robot-data with the upper body locked at ``q0``; cached per process.

    Raises ``ValueError`` for robots other than the supported ones (the closed-form leg IK relies on the
    Talos/HRP-2 leg layout: concurrent hip yaw-roll-pitch axes, knee pitch, concurrent ankle pitch-roll axes).
    """
    if name not in SUPPORTED_ROBOTS:
        raise ValueError(f"unknown robot {name!r}; supported: {', '.join(SUPPORTED_ROBOTS)}")
    import example_robot_data  # heavy import, only when a robot is really needed

    full = example_robot_data.load(name)
    q0 = np.asarray(full.q0, dtype=np.float64)
    model, (collision_model,) = pin.buildReducedModel(full.model, [full.collision_model], _locked_joints(full.model),
                                                      q0)
    q_ref = np.zeros(model.nq)
    for j in range(1, model.njoints):
        jf = full.model.getJointId(model.names[j])
        nq_j = model.joints[j].nq
        q_ref[model.joints[j].idx_q : model.joints[j].idx_q + nq_j] = q0[
            full.model.joints[jf].idx_q : full.model.joints[jf].idx_q + nq_j
        ]
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_ref)
    com = pin.centerOfMass(model, data, q_ref)
    lf, rf = model.getFrameId("left_sole_link"), model.getFrameId("right_sole_link")
    sole_z = 0.5 * (data.oMf[lf].translation[2] + data.oMf[rf].translation[2])
    return RobotModel(
        name=name,
        model=model,
        collision_model=collision_model,
        q_ref=q_ref,
        left=_leg_geometry(model, "left"),
        right=_leg_geometry(model, "right"),
        left_sole_frame=lf,
        right_sole_frame=rf,
        mass=float(sum(inertia.mass for inertia in model.inertias)),
        com_height=float(com[2] - sole_z),
        base_to_com=com - q_ref[:3],
        feet_width=float(data.oMf[lf].translation[1] - data.oMf[rf].translation[1]),
    )


def _locked_joints(model: pin.Model) -> list[int]:
    """The joints locked at q0: all but the free flyer and the ``leg_*`` joints."""
    names = model.names
    return [j for j in range(1, model.njoints) if names[j] != "root_joint" and not names[j].startswith("leg_")]


@functools.lru_cache(maxsize=2)
def load_visual_model(name: str = "talos") -> pin.GeometryModel:
    """The robot's visual meshes attached to the reduced model of :func:`load_robot` (same joints, same order), for
    the viewer; ``ValueError`` for an unsupported robot."""
    if name not in SUPPORTED_ROBOTS:
        raise ValueError(f"unknown robot {name!r}; supported: {', '.join(SUPPORTED_ROBOTS)}")
    import example_robot_data

    full = example_robot_data.load(name)
    model, (visual_model,) = pin.buildReducedModel(full.model, [full.visual_model], _locked_joints(full.model),
                                                   np.asarray(full.q0, dtype=np.float64))
    if list(model.names) != list(load_robot(name).model.names):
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
