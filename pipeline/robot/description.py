"""Robot descriptions: one small YAML file per robot says where its model comes from and how to walk it.

A description names the model's source (an example-robot-data name, or URDF + SRDF paths), the six leg joints of
each side (hip to ankle), the sole frames (a frame of the model, or an ankle frame plus a fixed offset), how the
reference posture is made (the model's SRDF posture, or solved: soles flat under the hips, CoM over the mid-feet,
knees bent by a given angle), the sole contact patch (given, or the footprint of the foot's collision mesh), the
collision pairs of the legs, and the step box of the sampler (given, or Talos's scaled by the leg length).

Every joint that is not a leg joint is locked at the reference posture. The shipped descriptions are in
``pipeline/robot/descriptions/`` (:data:`SHIPPED`); :func:`read_description` also takes the path of a user's file.
This module reads and validates files only (no Pinocchio): :func:`pipeline.robot.model.load_robot` builds the
model and checks the names against it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pipeline import validation

DESCRIPTION_SCHEMA = "blink.robot"
DESCRIPTION_SCHEMA_VERSION = 1
DESCRIPTIONS_DIR = Path(__file__).with_name("descriptions")
LEG_JOINTS = 6
TALOS_LEG_LENGTH = 0.812
"""m, Talos's hip-centre-to-sole distance with straight legs (0.38 + 0.325 + 0.107): the scale of derived boxes."""
TALOS_STEP_BOX = ((-0.45, -0.05, -0.45, -0.05), (0.45, 0.55, 0.45, 0.55))
"""m, Talos's sampling box (x_s, y_s, x_e, y_e): derived boxes are this one times leg length / 0.812 m."""


def shipped_names() -> tuple[str, ...]:
    """Names of the descriptions shipped with blink (``talos``, ``romeo``, ...)."""
    return tuple(sorted(p.stem for p in DESCRIPTIONS_DIR.glob("*.yaml")))


@dataclass(frozen=True)
class ModelSource:
    """Where the robot's model comes from: ``example_robot_data`` (a name), or ``urdf`` (+ optional ``srdf``,
    ``package_dirs``) paths, relative paths taken from the description file's folder."""

    example_robot_data: str | None = None
    urdf: Path | None = None
    srdf: Path | None = None
    package_dirs: tuple[Path, ...] = ()


@dataclass(frozen=True)
class SoleFrame:
    """A sole frame: ``frame`` of the model, moved by ``offset`` (3,) m in that frame (zero: the frame itself)."""

    frame: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ReferencePosture:
    """``kind`` ``model``: the model's reference posture (example-robot-data's ``q0``, from the SRDF; a URDF robot:
    the SRDF state ``state``, or zero). ``solved``: soles flat at (0, +-hip lateral offset, 0) under the hips (where
    the straight legs put them, for legs outside the closed form), base upright, the left knee bent by ``knee`` rad
    (the right one as the same base height gives), base moved until the CoM is over the mid-feet point."""

    kind: str = "model"
    knee: float | None = None
    state: str | None = None


@dataclass(frozen=True)
class SolePatch:
    """The sole contact rectangle in the sole frame, m: given (``x``, ``y``), or ``from_mesh`` (the rectangle
    around the foot collision geometry's vertices within ``mesh_height`` m of its lowest point)."""

    x: tuple[float, float] | None = None
    y: tuple[float, float] | None = None
    from_mesh: str | None = None
    mesh_height: float = 0.005


@dataclass(frozen=True)
class CollisionBox:
    """A collision volume the model lacks (Unitree G1's feet carry only four 5 mm spheres): a box of ``size``
    (3,) m centred at ``center`` (3,) m in ``frame``, axes parallel to it."""

    name: str
    frame: str
    size: tuple[float, float, float]
    center: tuple[float, float, float]


@dataclass(frozen=True)
class LegCollisions:
    """Collision geometries of the legs: every left-leg x right-leg pair, and the waist against ``waist_against``
    (the lower legs: a knee raised high); ``boxes`` are added to the model's collision geometries first."""

    left_leg: tuple[str, ...]
    right_leg: tuple[str, ...]
    waist: str | None = None
    waist_against: tuple[str, ...] = ()
    boxes: tuple[CollisionBox, ...] = ()

    def pairs(self) -> tuple[tuple[str, str], ...]:
        """The checked pairs, left x right first, then waist x each of ``waist_against``."""
        legs = [(a, b) for a in self.left_leg for b in self.right_leg]
        waist = [(self.waist, b) for b in self.waist_against] if self.waist else []
        return tuple(legs + waist)


@dataclass(frozen=True)
class RobotDescription:
    """One robot as blink walks it (see the module docstring); ``path`` is the file it was read from."""

    name: str
    source: ModelSource
    left_leg: tuple[str, ...]
    right_leg: tuple[str, ...]
    left_sole: SoleFrame
    right_sole: SoleFrame
    reference_posture: ReferencePosture
    sole_patch: SolePatch
    collision: LegCollisions
    step_box: tuple[tuple[float, ...], tuple[float, ...]] | None
    path: Path | None = None


def description_path(name_or_path: str | Path) -> Path:
    """The file of a shipped robot's description (``'talos'``) or the given path; ``ValueError`` if there is none."""
    text = str(name_or_path)
    shipped = DESCRIPTIONS_DIR / f"{text}.yaml"
    if "/" not in text and shipped.is_file():
        return shipped
    if text.endswith((".yaml", ".yml")) or "/" in text:
        path = Path(text)
        if not path.is_file():
            raise ValueError(f"{path}: no such robot description file")
        return path
    raise ValueError(f"unknown robot {text!r}; shipped: {', '.join(shipped_names())} (or a description "
                     "file robots/<name>.yaml)")


def read_description(name_or_path: str | Path) -> RobotDescription:
    """The description of a shipped robot (``'talos'``) or in a YAML file; ``ValueError`` (one line, naming the
    field) if it is missing or malformed. Parsed once per version (modification time, size) of the file."""
    path = description_path(name_or_path)
    stat = path.stat()
    return _read(str(path), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=16)
def _read(file: str, mtime_ns: int, size: int) -> RobotDescription:
    path = Path(file)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    try:
        return _parse(data, path)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


_KEYS = {"schema", "version", "name", "source", "legs", "soles", "reference_posture", "sole_patch", "collision",
         "step_box"}


def _mapping(where: str, value: Any, known: set[str], required: set[str] = frozenset()) -> dict:
    if not isinstance(value, dict):
        shown = repr(value)
        shown = shown if len(shown) <= 60 else f"{type(value).__name__} {shown[:40]}..."  # one line, not a whole file
        raise ValueError(f"{where}: expected a mapping, got {shown}")
    unknown = sorted(set(value) - known)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(map(str, unknown))}; known: {', '.join(sorted(known))}")
    missing = sorted(required - set(value))
    if missing:
        raise ValueError(f"{where}: missing key(s) {', '.join(missing)}")
    return value


def _name(where: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{where} must be a non-empty name, got {value!r}")
    return value


def _names(where: str, value: Any, length: int | None = None) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or (length is not None and len(value) != length):
        size = f"{length} " if length is not None else ""
        got = f"{len(value)} items" if isinstance(value, list) else repr(value)
        raise ValueError(f"{where} must be a list of {size}names, got {got}")
    return tuple(_name(f"{where}[{i}]", v) for i, v in enumerate(value))


def _interval(where: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ValueError(f"{where} must be [negative, positive] in m, got {value!r}")
    lo, hi = (validation.finite(where, v) for v in value)
    if not lo < 0.0 < hi:
        raise ValueError(f"{where} must be [negative, positive] around the sole frame, got {value!r}")
    return lo, hi


def _parse(data: Any, path: Path) -> RobotDescription:
    d = _mapping("description", data, _KEYS, {"schema", "version", "name", "source", "legs", "soles",
                                               "sole_patch", "collision"})
    if d["schema"] != DESCRIPTION_SCHEMA or d["version"] != DESCRIPTION_SCHEMA_VERSION:
        raise ValueError(f"schema must be {DESCRIPTION_SCHEMA} version {DESCRIPTION_SCHEMA_VERSION}, got "
                         f"{d['schema']!r} version {d['version']!r}")
    src = _mapping("source", d["source"], {"example_robot_data", "urdf", "srdf", "package_dirs"})
    if ("example_robot_data" in src) == ("urdf" in src):
        raise ValueError("source: give exactly one of example_robot_data (a name) and urdf (a path)")
    here = path.parent

    def file(key: str) -> Path | None:
        if key not in src:
            return None
        p = Path(_name(f"source.{key}", src[key]))
        p = p if p.is_absolute() else here / p
        if not p.is_file():
            raise ValueError(f"source.{key}: no such file {p}")
        return p

    source = ModelSource(
        example_robot_data=_name("source.example_robot_data", src["example_robot_data"])
        if "example_robot_data" in src else None,
        urdf=file("urdf"), srdf=file("srdf"),
        package_dirs=tuple(here / p for p in _names("source.package_dirs", src["package_dirs"]))
        if "package_dirs" in src else (),
    )
    legs = _mapping("legs", d["legs"], {"left", "right"}, {"left", "right"})
    left_leg = _names("legs.left", legs["left"], LEG_JOINTS)
    right_leg = _names("legs.right", legs["right"], LEG_JOINTS)
    soles = _mapping("soles", d["soles"], {"left", "right"}, {"left", "right"})

    def sole(side: str) -> SoleFrame:
        value = soles[side]
        if isinstance(value, str):
            return SoleFrame(_name(f"soles.{side}", value))
        m = _mapping(f"soles.{side}", value, {"frame", "offset"}, {"frame"})
        offset = m.get("offset", [0.0, 0.0, 0.0])
        if not isinstance(offset, list) or len(offset) != 3:
            raise ValueError(f"soles.{side}.offset must be [x, y, z] in m, got {offset!r}")
        return SoleFrame(_name(f"soles.{side}.frame", m["frame"]),
                         tuple(validation.finite(f"soles.{side}.offset", v) for v in offset))

    posture = _mapping("reference_posture", d.get("reference_posture", {"kind": "model"}),
                       {"kind", "knee", "state"}, {"kind"})
    kind = posture["kind"]
    if kind not in ("model", "solved"):
        raise ValueError(f"reference_posture.kind must be model or solved, got {kind!r}")
    knee = None
    if kind == "solved":
        if "knee" not in posture:
            raise ValueError("reference_posture: a solved posture needs knee (rad, the knee bend)")
        knee = validation.positive("reference_posture.knee", posture["knee"])
        if knee >= math.pi:
            raise ValueError(f"reference_posture.knee must be below pi rad, got {knee}")
    elif "knee" in posture:
        raise ValueError("reference_posture.knee is for kind solved")
    state = _name("reference_posture.state", posture["state"]) if "state" in posture else None

    patch = _mapping("sole_patch", d["sole_patch"], {"x", "y", "from_mesh", "mesh_height"})
    if ("from_mesh" in patch) == ("x" in patch or "y" in patch):
        raise ValueError("sole_patch: give either x and y (m) or from_mesh (a foot collision geometry)")
    if "from_mesh" in patch:
        sole_patch = SolePatch(from_mesh=_name("sole_patch.from_mesh", patch["from_mesh"]),
                               mesh_height=validation.positive("sole_patch.mesh_height",
                                                               patch.get("mesh_height", 0.005)))
    else:
        if "x" not in patch or "y" not in patch:
            raise ValueError("sole_patch: give both x and y")
        sole_patch = SolePatch(x=_interval("sole_patch.x", patch["x"]), y=_interval("sole_patch.y", patch["y"]))

    col = _mapping("collision", d["collision"], {"left_leg", "right_leg", "waist", "waist_against", "boxes"},
                   {"left_leg", "right_leg"})
    boxes = []
    given = col.get("boxes") or {}
    for name, box in _mapping("collision.boxes", given, set(given) if isinstance(given, dict) else set()).items():
        where = f"collision.boxes.{name}"
        b = _mapping(where, box, {"frame", "size", "center"}, {"frame", "size", "center"})
        size = tuple(validation.positive(f"{where}.size", v) for v in _list(f"{where}.size", b["size"]))
        center = tuple(validation.finite(f"{where}.center", v) for v in _list(f"{where}.center", b["center"]))
        if len(size) != 3 or len(center) != 3:
            raise ValueError(f"{where}: size and center are [x, y, z] in m")
        boxes.append(CollisionBox(_name(f"{where} (its name)", name), _name(f"{where}.frame", b["frame"]), size,
                                  center))
    collision = LegCollisions(
        left_leg=_names("collision.left_leg", col["left_leg"]),
        right_leg=_names("collision.right_leg", col["right_leg"]),
        waist=_name("collision.waist", col["waist"]) if "waist" in col else None,
        waist_against=_names("collision.waist_against", col["waist_against"]) if "waist_against" in col else (),
        boxes=tuple(boxes),
    )
    if collision.waist_against and collision.waist is None:
        raise ValueError("collision.waist_against needs collision.waist")
    box = None
    if "step_box" in d:
        b = _mapping("step_box", d["step_box"], {"lower", "upper"}, {"lower", "upper"})
        lower = tuple(validation.finite("step_box.lower", v) for v in _list("step_box.lower", b["lower"]))
        upper = tuple(validation.finite("step_box.upper", v) for v in _list("step_box.upper", b["upper"]))
        if len(lower) != len(upper) or len(lower) not in (validation.STEP_DIM, validation.TURNING_STEP_DIM):
            raise ValueError(f"step_box: lower and upper need 4 (or 6) coordinates each, got {len(lower)} and "
                             f"{len(upper)}")
        if not all(lo < hi for lo, hi in zip(lower, upper)):
            raise ValueError("step_box: every lower coordinate must be below its upper one")
        box = (lower, upper)
    return RobotDescription(
        name=_name("name", d["name"]), source=source, left_leg=left_leg, right_leg=right_leg,
        left_sole=sole("left"), right_sole=sole("right"),
        reference_posture=ReferencePosture(kind=kind, knee=knee, state=state), sole_patch=sole_patch,
        collision=collision, step_box=box, path=path,
    )


def _list(where: str, value: Any) -> list:
    if not isinstance(value, list):
        raise ValueError(f"{where} must be a list, got {value!r}")
    return value
