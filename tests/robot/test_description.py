"""Robot descriptions: the shipped ones load, bad ones get one line naming the field, a solved posture is what it
says (checked with Pinocchio directly)."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pipeline.robot.description import DESCRIPTIONS_DIR, read_description, shipped_names
from pipeline.robot.model import load_robot

TALOS = (DESCRIPTIONS_DIR / "talos.yaml").read_text()
ROMEO = (DESCRIPTIONS_DIR / "romeo.yaml").read_text()


def test_shipped_robots():
    assert {"talos", "romeo"} <= set(shipped_names())


def test_talos_pairs_are_the_leg_layout():
    # Written out by hand: thigh, shank, ankle, foot of the left leg against those of the right one, and the waist
    # against the shank, ankle and foot of both legs.
    left = [f"leg_left_{i}_link_0" for i in (3, 4, 5, 6)]
    right = [f"leg_right_{i}_link_0" for i in (3, 4, 5, 6)]
    lower = [f"leg_{s}_{i}_link_0" for s in ("left", "right") for i in (4, 5, 6)]
    expected = [(a, b) for a in left for b in right] + [("base_link_0", b) for b in lower]
    assert list(read_description("talos").collision.pairs()) == expected


def test_talos_card_names_its_source(robot):
    card = robot.card()
    assert card["name"] == "talos" and card["source"] == "example-robot-data talos"
    assert len(card["urdf_sha256"]) == 64 and card["mass_kg"] == pytest.approx(90.272, abs=1e-3)


def _write(tmp_path: Path, text: str) -> str:
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("old, new, message", [
    ("leg_left_3_joint, leg_left_4", "leg_left_9_joint, leg_left_4", r"legs.left\[2\]: the model has no joint"),
    ("left: [leg_left_1_joint, ", "left: [", r"legs.left must be a list of 6 names, got 5 items"),
    ("  left: left_sole_link", "  left: left_foot_frame", r"soles.left: the model has no frame 'left_foot_frame'"),
    ("  waist: base_link_0", "  waist: pelvis_0", r"collision: the model has no collision geometry 'pelvis_0'"),
    ("schema: blink.robot", "schema: blink.robots", r"schema must be blink.robot"),
    ("name: talos\n", "name: talos\ncolour: red\n", r"unknown key\(s\) colour"),
    ("  x: [-0.108, 0.097]", "  x: [0.01, 0.097]", r"sole_patch.x must be \[negative, positive\]"),
    ("  example_robot_data: talos", "  example_robot_data: talos3000", r"example-robot-data has no robot"),
    ("  waist: base_link_0", "  boxes: 3\n  waist: base_link_0", r"collision.boxes: expected a mapping"),
    ("  waist: base_link_0", "  boxes: {base_link_0: {frame: base_link, size: [1, 1, 1], center: [0, 0, 0]}}\n"
     "  waist: base_link_0", r"collision.boxes.base_link_0: the model already has a collision geometry"),
    ("left_leg: [leg_left_3_link_0,", "left_leg: [leg_right_3_link_0,",
     r"collision.left_leg\[0\]: leg_right_3_link_0 hangs from leg_right_3_joint, not from a joint of the left leg"),
])
def test_bad_descriptions_name_the_field(tmp_path, old, new, message):
    assert old in TALOS
    path = _write(tmp_path, TALOS.replace(old, new))
    with pytest.raises(ValueError, match=message) as info:
        load_robot(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_a_file_that_is_not_a_description_is_not_quoted_whole(tmp_path):
    """A text file given as a description parses as one long YAML string: the error shows its start, on one line."""
    path = tmp_path / "notes.yaml"
    path.write_text("".join(f"line {i} of some notes that are not a robot\n" for i in range(200)))
    with pytest.raises(ValueError, match=r"description: expected a mapping, got str 'line 0 of some") as info:
        load_robot(str(path))
    assert len(str(info.value)) < 200 + len(str(path)) and "\n" not in str(info.value)


def test_an_unreachable_reference_posture_is_refused(tmp_path):
    # Romeo's knee bends to 2.007 rad at most: a posture with the knees at 2.5 rad cannot be made.
    path = _write(tmp_path, ROMEO.replace("knee: 0.75", "knee: 2.5"))
    with pytest.raises(ValueError, match=r"reference_posture: .*KneePitch at 2.500 rad, outside its limits"):
        load_robot(path)


def _urdf_source(name: str, srdf: bool) -> str:
    """The ``source:`` of a description that loads example-robot-data's files of ``name`` as a user's URDF."""
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS[name]()
    lines = [f"  urdf: {loader.df_path}", f"  package_dirs: [{Path(loader.model_path).parent.parent}]"]
    if srdf:
        lines.append(f"  srdf: {loader.srdf_path}")
    return "source:\n" + "\n".join(lines) + "\n"


@pytest.mark.parametrize("name, text, srdf", [("talos", TALOS, True), ("romeo", ROMEO, False)])
def test_a_urdf_source_builds_the_same_robot(tmp_path, name, text, srdf):
    # The URDF (and SRDF) that example-robot-data loads, given as files: the same model, posture and collision
    # geometry (Talos's posture from the SRDF's half_sitting state, Romeo's solved).
    old = f"source:\n  example_robot_data: {name}\n"
    assert old in text
    robot = load_robot(_write(tmp_path, text.replace(old, _urdf_source(name, srdf))))
    shipped = load_robot(name)
    np.testing.assert_array_equal(robot.q_ref, shipped.q_ref)
    assert robot.mass == shipped.mass and robot.urdf_sha256 == shipped.urdf_sha256
    assert robot.collision_model.ngeoms == shipped.collision_model.ngeoms
    assert robot.source.endswith(".urdf")


def test_bad_urdf_sources_name_the_field(tmp_path):
    srdf = tmp_path / "bad.srdf"
    srdf.write_text("<robot name='x'><group_state name='half_sitting' group='all'><joint name='nope' value='1'/>")
    text = TALOS.replace("source:\n  example_robot_data: talos\n", _urdf_source("talos", False))
    with pytest.raises(ValueError, match="reference_posture: kind model needs a posture from the SRDF"):
        load_robot(_write(tmp_path, text))
    text = text.replace("source:\n", f"source:\n  srdf: {srdf}\n")
    with pytest.raises(ValueError, match="source.srdf: Pinocchio cannot read"):
        load_robot(_write(tmp_path, text))
    with pytest.raises(ValueError, match="reference_posture.state is for a URDF source"):
        load_robot(_write(tmp_path, TALOS.replace("  kind: model", "  kind: model\n  state: half_sitting")))


def test_unknown_robot():
    with pytest.raises(ValueError, match="unknown robot 'asimo'; shipped: .*romeo.*talos"):
        read_description("asimo")


# Where the solved postures put the left sole (the right one is the world origin): Romeo's hips are 0.096 m each
# side of the pelvis; G1's straight legs end 0.0645 + 0.052 + 0.0021 - 0.0001 = 0.1185 m out (its URDF's offsets).
SOLVED = {"romeo": (0.192, ("LKneePitch", "RKneePitch"), 0.75), "g1": (0.237, ("left_knee_joint",
                                                                             "right_knee_joint"), 0.9)}


@pytest.mark.parametrize("name", sorted(SOLVED))
def test_solved_postures_are_what_they_say(name):
    width, knees, bend = SOLVED[name]
    robot = load_robot(name)
    model, data = robot.model, robot.model.createData()
    q = robot.reference_configuration()
    pin.framesForwardKinematics(model, data, q)
    com = pin.centerOfMass(model, data, q)
    left, right = data.oMf[robot.left_sole_frame], data.oMf[robot.right_sole_frame]
    # soles flat on the ground plane, the CoM over their midpoint, the knees bent as asked
    for sole, y in ((left, width), (right, 0.0)):
        np.testing.assert_allclose(sole.rotation, np.eye(3), atol=1e-9)
        np.testing.assert_allclose(sole.translation[[0, 2]], 0.0, atol=1e-9)
        assert sole.translation[1] == pytest.approx(y, abs=5e-5)  # the URDF offsets above, to their 4 digits
    assert abs(com[0]) < 1e-9 and abs(com[1] - 0.5 * left.translation[1]) < 1e-6
    assert robot.com_height == pytest.approx(com[2], abs=1e-12)
    knee = [model.joints[model.getJointId(n)].idx_q for n in knees]
    assert q[knee[0]] == pytest.approx(bend, abs=1e-9)  # the left knee exactly: the base height is solved for it
    assert q[knee[1]] == pytest.approx(bend, abs=1e-4)  # the right one as that height gives (G1's CoM is 8e-5 m off)


def test_robot_masses():  # the whole robots' (upper bodies locked, not dropped): issue #14's 40.5 kg and 33.3 kg
    assert load_robot("romeo").mass == pytest.approx(40.5, abs=0.05)
    assert load_robot("g1").mass == pytest.approx(33.3, abs=0.05)


def test_a_step_box_not_given_is_talos_scaled_by_the_leg_length(tmp_path):
    text = ROMEO[: ROMEO.index("step_box:")]
    robot = load_robot(_write(tmp_path, text))
    scale = (0.32 + 0.29 + 0.0684) / (0.38 + 0.325 + 0.107)  # Romeo's thigh, shank, ankle to sole over Talos's
    np.testing.assert_allclose(robot.step_box, np.round(np.array([[-0.45, -0.05, -0.45, -0.05],
                                                                   [0.45, 0.55, 0.45, 0.55]]) * scale, 3))


def test_romeo_sole_patch_is_its_foot_print():
    # The lowest vertices of the foot mesh, read here with Pinocchio's geometry placements: every one lies in the
    # patch along x, and the patch is the narrower side of the foot's y extent, mirrored.
    robot = load_robot("romeo")
    model, geom = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(geom)
    q = robot.reference_configuration()
    pin.framesForwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata, q)
    gid = geom.getGeometryId("l_ankle_0")
    verts = np.array(geom.geometryObjects[gid].geometry.vertices())
    world = verts @ gdata.oMg[gid].rotation.T + gdata.oMg[gid].translation
    local = (world - data.oMf[robot.left_sole_frame].translation) @ data.oMf[robot.left_sole_frame].rotation
    low = local[local[:, 2] <= local[:, 2].min() + 0.005]
    assert robot.sole_x == pytest.approx((low[:, 0].min(), low[:, 0].max()), abs=1e-9)
    half = min(-low[:, 1].min(), low[:, 1].max())
    assert robot.sole_y == pytest.approx((-half, half), abs=1e-9)
    assert 0.15 < robot.sole_x[1] - robot.sole_x[0] < 0.25 and 0.08 < 2 * half < 0.14  # a foot, not a shin
