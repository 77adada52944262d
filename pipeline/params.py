"""Typed, validated parameters, read from ``params.yaml`` (or a preset, or any file given with ``--params``).

Each section of a params file maps to one frozen dataclass (:data:`SECTIONS`: robot, gait, demo, oracle, sample,
slice, refine, model, mpc). ``from_mapping`` validates every field and rejects unknown or missing keys, and
:func:`load_yaml` refuses unknown sections and checks every section of the file whichever one a stage reads, so a
typo is a one-line error rather than a silently ignored setting. A missing file given by path is an error; without
a path, ``./params.yaml`` is read if it exists (else every default applies). Presets hold only their differences,
on top of ``base: ../params.yaml`` (:func:`load_yaml`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml

from pipeline import validation

T = TypeVar("T")

DEFAULT_PARAMS_PATH = Path("params.yaml")


def _sequence(name: str, value: Any, length: int | None = None) -> tuple:
    """``value`` as a tuple (from a list or tuple) of ``length`` items if given, or ``ValueError``."""
    if not isinstance(value, (list, tuple)) or (length is not None and len(value) != length):
        size = f" of {length}" if length is not None else ""
        raise ValueError(f"{name} must be a list{size}, got {value!r}")
    return tuple(value)


def _floats(name: str, value: Any, length: int) -> tuple[float, ...]:
    """``value`` as a tuple of ``length`` finite floats, or ``ValueError``."""
    return tuple(validation.finite(name, v) for v in _sequence(name, value, length))


@dataclass(frozen=True)
class GaitParams:
    """Timing, swing shape and controller settings of the gait generator (SI units).

    Defaults follow the HRP-2 pattern generator of this line of work (Kajita et al. 2003 preview control as in
    Stasse et al. 2008): 5 ms control period, 1.6 s preview, 0.78 s single support, 0.1 s double-support ZMP
    transfers, 7 cm swing apex, Q = 1 and R = 1e-6 (hrpsys-base).
    """

    control_period: float = 0.005
    """Control period T of the preview controller and of the joint trajectory, s."""
    preview_horizon: float = 1.6
    """Length of the ZMP preview window, s."""
    initial_rest: float = 1.2
    """Time at rest in double support, ZMP at the middle of the initial feet, before the first transfer, s.
    Lets the preview controller anticipate the first transfer from a state at rest: with 1.2 s the start-up
    ZMP transient (2.1 mm) stays below the transfer errors (3.3 mm max); with 0.8 s it is 10 mm."""
    double_support: float = 0.1
    """Duration of each double-support ZMP transfer (onto the support sole; onto the new mid-feet point), s."""
    single_support: float = 0.78
    """Duration of the swing (single support on the right foot), s."""
    final_rest: float = 1.2
    """Time in the final double support after the last transfer, s. With 1.2 s the CoM ends within 1 mm and
    3.3 mm/s of the middle of the feet (1.6 s: 0.26 mm, 0.9 mm/s, at 40 % more ticks)."""
    swing_height: float = 0.07
    """Apex height of the swing sole above the ground, m."""
    preview_q: float = 1.0
    """Weight on the ZMP tracking error in the preview-control cost, 1/m^2."""
    preview_r: float = 1e-6
    """Weight on the jerk increment in the preview-control cost, s^6/m^2."""
    com_height: float | None = None
    """Constant CoM height above the soles, m; None takes the robot's reference-posture CoM height."""
    com_tracking: str = "com"
    """'com': the whole-body CoM follows the planned CoM (waist position corrected until it does);
    'waist': the waist is held at its reference-posture offset from the planned CoM (paper's waist-CoM
    constraint), and the whole-body CoM deviation from the plan is reported."""
    ik_tolerance: float = 1e-6
    """Convergence tolerance of the CoM correction, m (the closed-form leg IK is exact; the numeric one converges to
    1e-12). Numeric legs are corrected tick by tick: use 1e-9 there (presets/g1.yaml), at 1e-6 the ticks' leftover
    errors differ and the finite-difference ZMP moves by up to 0.1 mm (docs/robots.md)."""
    ik_max_iterations: int = 20
    """Iteration cap of the CoM correction (whole-trajectory passes; per tick for numeric legs); a trajectory that
    has not converged reports its residual."""

    def __post_init__(self) -> None:
        for name in ("control_period", "preview_horizon", "single_support", "double_support", "preview_q",
                     "preview_r", "ik_tolerance"):
            validation.positive(name, getattr(self, name))
        for name in ("initial_rest", "final_rest", "swing_height"):
            validation.non_negative(name, getattr(self, name))
        if self.com_height is not None:
            validation.positive("com_height", self.com_height)
        validation.positive_int("ik_max_iterations", self.ik_max_iterations)
        if self.com_tracking not in ("com", "waist"):
            raise ValueError(f"com_tracking must be 'com' or 'waist', got {self.com_tracking!r}")
        if self.preview_horizon < self.control_period:
            raise ValueError("preview_horizon must be at least one control_period")
        for name in ("initial_rest", "double_support", "single_support", "final_rest"):
            ticks = getattr(self, name) / self.control_period
            if abs(ticks - round(ticks)) > 1e-6:  # the tick grid would cut the phase (rounded, silently)
                raise ValueError(f"{name} ({getattr(self, name):g} s) must be a whole number of control periods "
                                 f"({self.control_period:g} s), got {ticks:.4g}")

    @property
    def duration(self) -> float:
        """Total duration of one step trajectory, s."""
        return self.initial_rest + 2 * self.double_support + self.single_support + self.final_rest


@dataclass(frozen=True)
class RobotParams:
    """The robot every stage walks (``--robot`` on the command line)."""

    name: str = "talos"
    """A shipped robot description (``talos``, ``romeo``, ``g1``: pipeline/robot/descriptions/) or the path of a
    description file (``robots/<name>.yaml``)."""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"name must be a robot name or the path of a robot description, got {self.name!r}")


@dataclass(frozen=True)
class DemoParams:
    """The step walked by the ``gait`` stage (``blink run`` / ``dvc repro``)."""

    step: tuple[float, float, float, float] = (0.0, 0.17, 0.2, 0.17)
    """m, swing (left) sole start and landing (x_s, y_s, x_e, y_e) in the support (right) sole frame."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "step", _floats("step", self.step, 4))


@dataclass(frozen=True)
class SliceParams:
    """f over a grid of landing positions for a fixed swing start (stage ``f_slice``; ``refine`` draws its leaves)."""

    start: tuple[float, float] = (0.0, 0.17)
    """m, swing start (x_s, y_s)."""
    x_e: tuple[float, float] = (-0.45, 0.45)
    """m, range of the landing x_e."""
    y_e: tuple[float, float] = (-0.05, 0.55)
    """m, range of the landing y_e."""
    resolution: tuple[int, int] = (37, 31)
    """Grid points along x_e, y_e (at least 2 each)."""
    landing_yaws: tuple[float, ...] = (-0.4, 0.0, 0.4)
    """rad, landing yaws theta_e of the turning slices (stage ``yaw_slice``: one (x_e, y_e) grid each, theta_s 0)."""
    yaw_landing_y: float = 0.2
    """m, the landing y_e of the turning slice over (x_e, theta_e)."""
    yaw_range: tuple[float, float] = (-0.8, 0.8)
    """rad, range of theta_e of that slice."""
    yaw_resolution: int = 33
    """Grid points along theta_e (at least 2)."""

    def __post_init__(self) -> None:
        for name in ("start", "x_e", "y_e", "yaw_range"):
            object.__setattr__(self, name, _floats(name, getattr(self, name), 2))
        res = _sequence("resolution", self.resolution, 2)
        res = tuple(validation.positive_int("resolution", v) for v in res)
        if min(res) < 2:
            raise ValueError("resolution needs at least 2 x 2 points")
        object.__setattr__(self, "resolution", res)
        yaws = tuple(validation.finite("landing_yaws", v) for v in _sequence("landing_yaws", self.landing_yaws))
        if not yaws:
            raise ValueError("landing_yaws needs at least one yaw")
        object.__setattr__(self, "landing_yaws", yaws)
        validation.finite("yaw_landing_y", self.yaw_landing_y)
        if validation.positive_int("yaw_resolution", self.yaw_resolution) < 2:
            raise ValueError("yaw_resolution needs at least 2 points")


TERM_NAMES = (
    "joint_position",
    "joint_velocity",
    "collision",
    "zmp_support",
    "zmp_max_deviation",
    "zmp_rms_deviation",
    "reach",
)
"""The constraint terms of f, in storage order."""


@dataclass(frozen=True)
class OracleParams:
    """Safety margins and scales of the terms of f (SI units), and the sole contact rectangle.

    Each term is t_i = (margin_i - safety_i) / scale_i, with margin_i the worst value over the trajectory (every
    control tick), and f = min_i t_i: f > 0 feasible. Scales make one unit of f mean "comfortably away" in every
    term (10 deg, 2 rad/s, 5 cm...). The 2010 HRP-2 study used 2.5 cm of collision margin and 3 deg of joint
    margin; here the collision safety is 5 mm because the convex hulls of Talos's thighs are only 11 mm apart
    standing still (hulls are conservative: see docs/feasibility.md).
    """

    joint_position_safety: float = 0.0524
    """rad (3 deg) kept from the URDF position limits of the 12 leg joints."""
    joint_position_scale: float = 0.1745
    """rad (10 deg)."""
    joint_velocity_safety: float = 0.5
    """rad/s kept from the URDF velocity limits."""
    joint_velocity_scale: float = 2.0
    """rad/s."""
    collision_safety: float = 0.005
    """m kept between the convex hulls of the checked link pairs."""
    collision_scale: float = 0.05
    """m."""
    zmp_support_safety: float = 0.01
    """m kept between the multi-body ZMP and the edges of the support polygon."""
    zmp_support_scale: float = 0.05
    """m."""
    zmp_max_deviation: float = 0.05
    """m, largest allowed distance between the multi-body ZMP and the ZMP reference."""
    zmp_max_deviation_scale: float = 0.05
    """m."""
    zmp_rms_deviation: float = 0.02
    """m, largest allowed root-mean-square distance between the multi-body ZMP and the ZMP reference."""
    zmp_rms_deviation_scale: float = 0.02
    """m."""
    reach_scale: float = 0.05
    """m; the reach margin is how far each hip-ankle distance stays inside [|thigh - shank|, thigh + shank]."""
    sole_x: tuple[float, float] | None = None
    """m, sole contact patch along x in the sole frame; None: the robot description's (Talos: (-0.108, 0.097),
    the mesh vertices of leg_*_6_link at the sole plane)."""
    sole_y: tuple[float, float] | None = None
    """m, sole contact patch along y in the sole frame; None: the robot description's (Talos: (-0.062, 0.062))."""
    collision_tolerance: float = 1e-5
    """m, accuracy of the minimum hull distance over the trajectory."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("sole_x", "sole_y"):
                if value is None:
                    continue
                value = _sequence(f.name, value, 2)
                lo, hi = (validation.finite(f.name, v) for v in value)
                if not lo < 0.0 < hi:
                    raise ValueError(f"{f.name} must be (negative, positive) around the sole frame, got {value}")
                object.__setattr__(self, f.name, (lo, hi))
            elif f.name.endswith("_scale") or f.name == "collision_tolerance":
                validation.positive(f.name, value)
            else:
                validation.non_negative(f.name, value)

    def safety_and_scale(self) -> tuple[np.ndarray, np.ndarray]:
        """(7,) safety margins and (7,) scales in the order of :data:`TERM_NAMES`."""
        safety = np.array([self.joint_position_safety, self.joint_velocity_safety, self.collision_safety,
                           self.zmp_support_safety, 0.0, 0.0, 0.0])
        scale = np.array([self.joint_position_scale, self.joint_velocity_scale, self.collision_scale,
                          self.zmp_support_scale, self.zmp_max_deviation_scale, self.zmp_rms_deviation_scale,
                          self.reach_scale])
        return safety, scale


MAX_SAMPLES = 10_000_000
MAX_SAMPLES_WHY = ("one samples or tree file is held in memory while it is written (about 200 bytes a sample); "
                   "split a larger run into several files")
"""Largest budget of one file: 10 M samples are ~2 GB in memory and ~14 h of f on 2 cores at 200 samples/s."""
MAX_CHUNK = 65_536
MAX_JOBS = 1024


@dataclass(frozen=True)
class SampleParams:
    """Uniform sampling of the step box (``blink sample``, DVC stage ``sample``).

    The box contains the feasible steps of Talos (landing x_e in about [-0.3, 0.3] m, y_e in [0.13, 0.41] m for a
    start at (0, 0.17)) and a generous band of infeasible ones around them, including crossed feet (y < 0.1).
    A box of 6 coordinates (x_s, y_s, theta_s, x_e, y_e, theta_e) samples turning steps (#15; yaws in rad,
    ``presets/yaw.yaml``).
    """

    budget: int = 512
    """Number of samples (ids 0 .. budget-1)."""
    seed: int = 0
    """Seed of the sample sequence; chunk i draws from numpy SeedSequence([seed, i])."""
    chunk_size: int = 32
    """Samples per chunk: the unit of parallel work and of atomic commits (at most one chunk per worker is lost
    in a crash)."""
    jobs: int = 2
    """Local worker processes."""
    lower: tuple[float, ...] | None = None
    """m, lower corner of the box (x_s, y_s, x_e, y_e), or (x_s, y_s, theta_s, x_e, y_e, theta_e) in m and rad;
    None: the robot description's step box (Talos: (-0.45, -0.05, -0.45, -0.05))."""
    upper: tuple[float, ...] | None = None
    """m (and rad), upper corner of the box; None: the robot description's (Talos: (0.45, 0.55, 0.45, 0.55))."""
    out: str = "data/samples.h5"
    """Output file."""

    def __post_init__(self) -> None:
        validation.positive_int("budget", self.budget, MAX_SAMPLES, MAX_SAMPLES_WHY)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        validation.positive_int("chunk_size", self.chunk_size, MAX_CHUNK, "a chunk is one task of one worker")
        validation.positive_int("jobs", self.jobs, MAX_JOBS)
        if (self.lower is None) != (self.upper is None):
            raise ValueError("give both lower and upper, or neither (the robot's step box)")
        if self.lower is None:
            return
        lower, upper = validation.as_bounds(self.lower, self.upper)
        if lower.size not in (validation.STEP_DIM, validation.TURNING_STEP_DIM):
            raise ValueError(f"the step box has 4 coordinates {validation.STEP_FIELDS} or 6 "
                             f"{validation.TURNING_STEP_FIELDS}, got {lower.size}")
        object.__setattr__(self, "lower", tuple(lower.tolist()))
        object.__setattr__(self, "upper", tuple(upper.tolist()))


REFINE_RULES = ("tree2010", "straddle", "active")
RULE_SETTINGS = {
    "tree2010": ("batch", "rho_boost", "candidates", "fps_margin", "lookahead"),
    "straddle": ("batch", "straddle_candidates", "straddle_neighbours", "straddle_clip"),
    "active": ("active_pool", "active_growth", "active_min_batch"),
}
"""The refine settings only some rules read, by rule: a run's identity keeps those of its own rule (the others
cannot change its tree), besides the settings every rule reads (budget, rule, k_max, seed)."""


@dataclass(frozen=True)
class RefineParams:
    """Adaptive refinement of the samples with the box tree (``blink refine``, DVC stage ``refine``)."""

    budget: int = 512
    """New f evaluations chosen by the tree (on top of data/samples.h5)."""
    rule: str = "tree2010"
    """Where new samples go: ``tree2010`` (the paper's box tree, :func:`pipeline.sampling.tree.refine`),
    ``straddle`` (Lipschitz straddle, :func:`pipeline.sampling.straddle.straddle_refine`) or ``active``
    (uncertainty sampling, :func:`pipeline.sampling.active.active_refine`)."""
    rho_boost: float = 0.5
    """Probability of sampling the frontier set."""
    k_max: int | None = None
    """Split threshold; None: 2 d."""
    batch: int = 16
    """Points per round (evaluated in parallel)."""
    candidates: int = 40
    """Uniform candidates per farthest-point sampling."""
    fps_margin: float = 0.0
    """Farthest-point sampling keeps away from the samples in the leaf's box grown by this many box widths on each
    side (0: the leaf's own samples only, which pushes new samples onto the box faces). 0.5 was better on the
    analytic benchmark (bench_tree) but worse on the full preset with two seeds (docs/results.md)."""
    lookahead: bool = False
    """Rule tree2010: propose each round from the tree one round behind, while the previous round is still being
    evaluated (its points count as the round's own), so the workers never wait for the tree; the other rules
    ignore it."""
    straddle_candidates: int = 100
    """Rule straddle: uniform candidates per new sample."""
    straddle_neighbours: int = 8
    """Rule straddle: nearest samples a candidate's score looks at."""
    straddle_clip: float | None = 0.1
    """Rule straddle: |f| clipped to this before it certifies a ball (m-free, f's units; None: no clipping). Feasible
    f tops out at 0.125 on Talos while the reach cliff reaches -15."""
    active_pool: int = 200_000
    """Rule active: uniform candidates per round."""
    active_growth: float = 0.1
    """Rule active: a round adds this share of the samples so far ..."""
    active_min_batch: int = 1000
    """Rule active: ... and at least this many."""
    seed: int = 1
    """Seed of the tree's random choices (independent of [sample].seed)."""
    samples: str = "data/samples.h5"
    """Initial samples."""
    out: str = "data/tree.h5"
    """Tree and all samples."""

    def __post_init__(self) -> None:
        validation.positive_int("budget", self.budget, MAX_SAMPLES, MAX_SAMPLES_WHY)
        if self.rule not in REFINE_RULES:
            raise ValueError(f"rule must be one of {', '.join(REFINE_RULES)}, got {self.rule!r}")
        validation.positive_int("straddle_candidates", self.straddle_candidates)
        validation.positive_int("active_pool", self.active_pool)
        validation.positive_int("active_min_batch", self.active_min_batch)
        validation.non_negative("active_growth", self.active_growth)
        validation.positive_int("straddle_neighbours", self.straddle_neighbours)
        if self.straddle_clip is not None and not validation.finite("straddle_clip", self.straddle_clip) > 0:
            raise ValueError(f"straddle_clip must be positive or null, got {self.straddle_clip}")
        rho = validation.finite("rho_boost", self.rho_boost)
        if not 0.0 <= rho <= 1.0:
            raise ValueError(f"rho_boost must be in [0, 1], got {rho}")
        if self.k_max is not None:
            validation.positive_int("k_max", self.k_max)
        validation.positive_int("batch", self.batch)
        validation.positive_int("candidates", self.candidates)
        validation.non_negative("fps_margin", self.fps_margin)
        if not isinstance(self.lookahead, bool):
            raise ValueError(f"lookahead must be true or false, got {self.lookahead!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")


@dataclass(frozen=True)
class ModelParams:
    """Leaf models, export, evaluation and publishing (stages fit, export, evaluate, publish)."""

    name: str = "talos_step"
    """Model name: models/<name>.npz, models/registry/<name>/<version>/."""
    kind: str = "steps"
    """steps: boosted trees on step features behind a box-tree gate (pipeline.model.step_model); leaves: the
    paper's leaf models in the refinement tree (pipeline.model.leaf_models)."""
    hip_offset: float = 0.085
    """m, lateral pelvis-to-hip-joint distance (Talos; features of kind steps)."""
    learning_rate: float | tuple[float, ...] = (0.1, 0.2, 0.3)
    """kind steps: boosting learning rate; a list is a grid (3-fold cross-validation on the samples, best F1)."""
    max_leaf_nodes: int | tuple[int, ...] = (31, 63)
    """kind steps: leaves per boosted tree; a list is a grid (as learning_rate)."""
    max_depth: int | None = 8
    """kind steps: levels per boosted tree at most (None: no limit). The evaluator descends each of the 100 trees
    to its deepest leaf, so an exact query costs about trees x depth steps (docs/results.md, session 10)."""
    gate_probes: int = 256
    """kind steps: classifier queries per gate box."""
    gate_exact_volume: float = 0.02
    """kind steps: the gate stops splitting when its uncertain boxes cover at most this share of the step box."""
    gate_max_leaves: int = 100_000
    """kind steps: ... or at this many leaves."""
    variant: str = "auto"
    """Leaf fit: lsq, svr, logit, or auto (the best on held-out samples)."""
    clip: float | tuple[float, ...] = (1.0, 0.25, 0.1, 0.05)
    """Targets are clip(f, -clip, clip); a list is a grid: every value is tried on held-out samples (with every
    ``min_samples`` and, for ``auto``, every variant) and the best is kept."""
    ridge: float = 1e-3
    """Regularisation of the leaf fits."""
    min_samples: int | None | tuple[int | None, ...] = (None, 60)
    """Training samples per fitted leaf at least (neighbours fill in); None: 2 x 15; a list is a grid (as clip)."""
    holdout: float = 0.2
    """Share of the samples held out to compare the settings."""
    selection_beta: float = 0.5
    """The held-out comparison keeps the best F_beta of "feasible": beta < 1 weighs precision more than recall."""
    threshold: float = 0.0
    """feasible iff f_hat > threshold."""
    conservative_precision: float = 0.999
    """The conservative operating point: the lowest threshold whose held-out precision reaches this..."""
    conservative_lower_bound: float = 0.995
    """...with a one-sided 95 % Clopper-Pearson lower bound at least this (pipeline.model.metrics)."""
    seed: int = 0
    """Seed of the held-out split."""
    test_budget: int = 400
    """Fresh uniform test steps for `blink evaluate` (true f computed)."""
    test_seed: int = 1000
    """Seed of the test set: must differ from [sample].seed (never used for training)."""
    curve_points: int = 4
    """Points of the precision/recall-vs-samples curve."""
    baseline_max: int | None = None
    """The RBF SVC baseline of `blink evaluate` trains on at most this many uniform samples (None: as many as the
    model's training samples). An SVC's fit grows with the square of its samples: at 300 000 (the yaw preset) it
    would take hours; the comparison at equal budgets is ``benchmarks/bench_models.py``'s."""
    version: str = "0.1.0"
    """Version published by `blink publish`."""
    dvc_remote: str | None = None
    """DVC remote to push published models to (None: no push)."""

    def __post_init__(self) -> None:
        validation.plain_file_name("name", self.name)
        if self.kind not in ("steps", "leaves"):
            raise ValueError(f"kind must be steps or leaves, got {self.kind!r}")
        validation.positive("hip_offset", self.hip_offset)
        rates = tuple(self.learning_rate) if isinstance(self.learning_rate, (list, tuple)) else (self.learning_rate,)
        if not rates or any(not 0 < validation.positive("learning_rate", r) <= 1 for r in rates):
            raise ValueError(f"learning_rate must be in (0, 1] or a non-empty list of such, got {self.learning_rate!r}")
        object.__setattr__(self, "learning_rate", tuple(float(r) for r in rates))
        nodes = tuple(self.max_leaf_nodes) if isinstance(self.max_leaf_nodes, (list, tuple)) else (self.max_leaf_nodes,)
        if not nodes or any(validation.positive_int("max_leaf_nodes", n) < 2 for n in nodes):
            raise ValueError(f"max_leaf_nodes must be >= 2 or a non-empty list of such, got {self.max_leaf_nodes!r}")
        object.__setattr__(self, "max_leaf_nodes", tuple(int(n) for n in nodes))
        if self.max_depth is not None:
            validation.positive_int("max_depth", self.max_depth)
        validation.positive_int("gate_probes", self.gate_probes)
        v = validation.finite("gate_exact_volume", self.gate_exact_volume)
        if not 0.0 <= v <= 1.0:
            raise ValueError(f"gate_exact_volume must be in [0, 1], got {v}")
        validation.positive_int("gate_max_leaves", self.gate_max_leaves)
        if self.variant not in ("auto", "lsq", "svr", "logit"):
            raise ValueError(f"variant must be auto, lsq, svr or logit, got {self.variant!r}")
        clips = tuple(self.clip) if isinstance(self.clip, (list, tuple)) else (self.clip,)
        if not clips:
            raise ValueError("clip must be a positive number or a non-empty list of them")
        object.__setattr__(self, "clip", tuple(validation.positive("clip", c) for c in clips))
        validation.positive("ridge", self.ridge)
        validation.positive("selection_beta", self.selection_beta)
        mins = tuple(self.min_samples) if isinstance(self.min_samples, (list, tuple)) else (self.min_samples,)
        if not mins:
            raise ValueError("min_samples must be null, a positive integer or a non-empty list of them")
        object.__setattr__(self, "min_samples",
                           tuple(None if m is None else validation.positive_int("min_samples", m) for m in mins))
        h = validation.finite("holdout", self.holdout)
        if not 0.0 < h < 1.0:
            raise ValueError(f"holdout must be in (0, 1), got {h}")
        validation.finite("threshold", self.threshold)
        if self.baseline_max is not None:
            validation.positive_int("baseline_max", self.baseline_max)
        for name in ("conservative_precision", "conservative_lower_bound"):
            v = validation.finite(name, getattr(self, name))
            if not 0.0 < v < 1.0:
                raise ValueError(f"{name} must be in (0, 1), got {v}")
        validation.positive_int("test_budget", self.test_budget, MAX_SAMPLES, MAX_SAMPLES_WHY)
        validation.positive_int("curve_points", self.curve_points)
        for name in ("seed", "test_seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
        if not isinstance(self.version, str) or not self.version or "/" in self.version or self.version.startswith("."):
            raise ValueError(f"version must be a plain string like 0.1.0, got {self.version!r}")


WALK_PLANS = ("straight", "turning", "lateral", "start_stop")
"""Footstep plans of the walking MPC (:func:`pipeline.mpc.lmpc.walk_plan`)."""


@dataclass(frozen=True)
class LMPCParams:
    """Horizon, model and weights of the LMPC (SI units)."""

    period: float = 0.02
    """T, s."""
    horizon: int = 75
    """N samples (N T = 1.5 s)."""
    com_height: float = 0.814
    """h, m (HRP-2 sized; Talos: 0.8767, preset ``mpc_talos``)."""
    jerk_weight: float = 1e-6
    """alpha."""
    velocity_weight: float = 1.0
    """beta, on the CoM velocity error to the plan's reference velocity."""
    zmp_weight: float = 4.0
    """gamma, on the ZMP distance to the support-rectangle centre (ZMP centring). gamma / beta = 4 gives ~10-20
    active constraints of 150 at steady state (the paper: at most m / 10), more under pushes."""
    foot_length: float = 0.2
    """m, length of the support rectangle (x in the foot frame)."""
    foot_width: float = 0.1
    """m, width of the support rectangle (y in the foot frame)."""

    def __post_init__(self) -> None:
        for name in ("period", "com_height", "jerk_weight", "foot_length", "foot_width"):
            validation.positive(name, getattr(self, name))
        for name in ("velocity_weight", "zmp_weight"):
            validation.non_negative(name, getattr(self, name))
        validation.positive_int("horizon", self.horizon)


@dataclass(frozen=True)
class PushParams:
    """A sudden change of the CoM velocity during a walk."""

    time: float
    """s after the start of the walk."""
    velocity: tuple[float, float]
    """m/s, the change of the CoM velocity (x, y)."""

    def __post_init__(self) -> None:
        validation.non_negative("time", self.time)
        object.__setattr__(self, "time", float(self.time))
        object.__setattr__(self, "velocity", _floats("velocity", self.velocity, 2))


@dataclass(frozen=True)
class WalkParams:
    """One recorded walk: ``data/walks/<name>.h5``."""

    name: str
    """File name of the walk (data/walks/<name>.h5)."""
    plan: str
    """Footstep plan: one of :data:`WALK_PLANS`."""
    push: PushParams | None = None
    """Push during the walk, or None."""

    def __post_init__(self) -> None:
        validation.plain_file_name("name", self.name)
        if self.plan not in WALK_PLANS:
            raise ValueError(f"plan must be one of {', '.join(WALK_PLANS)}, got {self.plan!r}")
        if isinstance(self.push, Mapping):
            object.__setattr__(self, "push", from_mapping(PushParams, self.push, "push", nested=True))
        elif self.push is not None and not isinstance(self.push, PushParams):
            raise ValueError(f"push must be a mapping with time and velocity, got {self.push!r}")


@dataclass(frozen=True)
class MPCParams:
    """The walking LMPC, its recorded walks and the solver benchmark (stages ``record_walks``, ``bench_mpc``)."""

    lmpc: LMPCParams = LMPCParams()
    """The LMPC of every walk."""
    duration: float = 10.0
    """s per walk (duration / period QPs)."""
    bench_repeats: int = 3
    """Every QP is timed this many times from the same solver state; the best is kept beside the first."""
    drift_iterations: tuple[int, ...] = (2,)
    """Iteration limits of PLDP (warm, no removal) in the closed loop against the exact walk."""
    walks: tuple[WalkParams, ...] = (WalkParams("straight", "straight"),)
    """The recorded walks (names unique)."""

    def __post_init__(self) -> None:
        if isinstance(self.lmpc, Mapping):
            object.__setattr__(self, "lmpc", from_mapping(LMPCParams, self.lmpc, "lmpc", nested=True))
        elif not isinstance(self.lmpc, LMPCParams):
            raise ValueError(f"lmpc must be a mapping of LMPC parameters, got {self.lmpc!r}")
        validation.positive("duration", self.duration)
        object.__setattr__(self, "duration", float(self.duration))
        validation.positive_int("bench_repeats", self.bench_repeats)
        iterations = self.drift_iterations
        if not isinstance(iterations, (list, tuple)) or not iterations:
            raise ValueError(f"drift_iterations must be a non-empty list of iteration limits, got {iterations!r}")
        object.__setattr__(self, "drift_iterations",
                           tuple(validation.positive_int("drift_iterations", it) for it in iterations))
        walks = _sequence("walks", self.walks)
        if not walks:
            raise ValueError("walks must be a non-empty list of walks")
        walks = tuple(from_mapping(WalkParams, w, f"walks[{i}]", nested=True) if isinstance(w, Mapping) else w
                      for i, w in enumerate(walks))
        for i, w in enumerate(walks):
            if not isinstance(w, WalkParams):
                raise ValueError(f"walks[{i}] must be a mapping with name, plan and push, got {w!r}")
        names = [w.name for w in walks]
        if len(set(names)) != len(names):
            raise ValueError(f"walk names must be unique, got {', '.join(names)}")
        object.__setattr__(self, "walks", walks)


SECTIONS: dict[str, type] = {"robot": RobotParams, "gait": GaitParams, "demo": DemoParams, "oracle": OracleParams,
                             "sample": SampleParams, "slice": SliceParams, "refine": RefineParams,
                             "model": ModelParams, "mpc": MPCParams}
"""The sections of a params file and their dataclasses."""


def from_mapping(cls: type[T], data: Mapping[str, Any] | None, section: str, *, nested: bool = False,
                 source: str = "params.yaml") -> T:
    """Build dataclass ``cls`` from ``data``, rejecting unknown and missing keys with a one-line ``ValueError``.

    The error starts with ``<source> [<section>]``; ``nested``: ``data`` is part of a section, the error names
    ``section`` alone (the enclosing section adds the rest).
    """
    where = section if nested else f"{source} [{section}]"
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: expected a mapping of keys, got {data!r}")
    data = dict(data)
    known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
    required = [f.name for f in fields(cls)  # type: ignore[arg-type]
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    missing = [k for k in required if k not in data]
    if missing:
        raise ValueError(f"{where}: missing key(s) {', '.join(missing)}")
    try:
        return cls(**data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def load_yaml(path: str | Path | None = None) -> dict[str, Any]:
    """The parameters of a params file as a plain dict (the view DVC and the model card record), every section
    validated: an unknown section or key is a one-line ``ValueError`` whichever stage reads the file.

    ``path`` None: ``./params.yaml`` if it exists, else no parameters (every default). A given path that does not
    exist is an error. A file may start from another, ``base: <path relative to the file>``: its sections are
    deep-merged onto the base's (mappings key by key, any other value replaces the base's); presets are written so.
    """
    if path is None:
        if not DEFAULT_PARAMS_PATH.exists():
            return {}
        path = DEFAULT_PARAMS_PATH
    data = _read_merged(Path(path), ())
    _validate(data, str(path))
    return data


def _read_merged(path: Path, seen: tuple[Path, ...]) -> dict[str, Any]:
    """``path``'s sections merged onto those of its ``base`` chain (each file validated on its own)."""
    resolved = path.resolve()
    if resolved in seen:
        raise ValueError(f"{path}: circular base ({' -> '.join(str(p) for p in (*seen, resolved))})")
    data = _read_file(path)
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str) or not base:
        raise ValueError(f"{path}: base must be the path of a params file, got {base!r}")
    return deep_merge(_read_merged(path.parent / base, (*seen, resolved)), data)


def _read_file(path: Path) -> dict[str, Any]:
    if path.is_dir():
        raise ValueError(f"{path}: a folder, not a params file")
    if not path.is_file():
        raise ValueError(f"{path}: {'not a regular file' if path.exists() else 'no such params file'}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    unknown = sorted(str(k) for k in set(data) - set(SECTIONS) - {"base"})
    if unknown:
        raise ValueError(f"{path}: unknown section(s) {', '.join(unknown)}; known: {', '.join(SECTIONS)}, base")
    _validate({k: v for k, v in data.items() if k != "base"}, str(path))
    return data


def _validate(data: Mapping[str, Any], source: str) -> None:
    for name, cls in SECTIONS.items():
        if name in data:
            from_mapping(cls, data[name], name, source=source)


def deep_merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` updated by ``override``: mappings merged key by key (recursively), any other value replaced."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def robot_params(path: str | Path | None = None, **overrides: Any) -> RobotParams:
    """The ``robot`` section of ``path`` as :class:`RobotParams`, with non-None ``overrides`` applied (``name``: the
    ``--robot`` option)."""
    try:
        return _with_overrides(RobotParams, path, "robot", overrides)
    except ValueError as exc:
        raise ValueError(str(exc).replace("(--name)", "(--robot)")) from None


def gait_params(path: str | Path | None = None) -> GaitParams:
    """The ``gait`` section of ``path`` as :class:`GaitParams`."""
    return from_mapping(GaitParams, load_yaml(path).get("gait"), "gait")


def oracle_params(path: str | Path | None = None) -> OracleParams:
    """The ``oracle`` section of ``path`` as :class:`OracleParams`."""
    return from_mapping(OracleParams, load_yaml(path).get("oracle"), "oracle")


def _with_overrides(cls: type[T], path: str | Path | None, section: str, overrides: Mapping[str, Any]) -> T:
    """Section ``section`` of ``path`` with the non-None ``overrides`` (command-line options) applied; an error
    names the file for a value from the file and the options for a value from the command line."""
    source = str(path) if path is not None else str(DEFAULT_PARAMS_PATH)
    base = from_mapping(cls, load_yaml(path).get(section), section, source=source)
    given = {k: v for k, v in overrides.items() if v is not None}
    if not given:
        return base
    try:
        return dataclasses.replace(base, **given)
    except (TypeError, ValueError) as exc:
        options = ", ".join("--" + k.replace("_", "-") for k in given)
        raise ValueError(f"command line ({options}): {exc}") from None


def sample_params(path: str | Path | None = None, **overrides: Any) -> SampleParams:
    """The ``sample`` section of ``path`` as :class:`SampleParams`, with non-None ``overrides`` applied."""
    return _with_overrides(SampleParams, path, "sample", overrides)


def refine_params(path: str | Path | None = None, **overrides: Any) -> RefineParams:
    """The ``refine`` section of ``path`` as :class:`RefineParams`, with non-None ``overrides`` applied."""
    return _with_overrides(RefineParams, path, "refine", overrides)


def model_params(path: str | Path | None = None, **overrides: Any) -> ModelParams:
    """The ``model`` section of ``path`` as :class:`ModelParams`, with non-None ``overrides`` applied."""
    return _with_overrides(ModelParams, path, "model", overrides)


def demo_params(path: str | Path | None = None) -> DemoParams:
    """The ``demo`` section of ``path`` as :class:`DemoParams`."""
    return from_mapping(DemoParams, load_yaml(path).get("demo"), "demo")


def slice_params(path: str | Path | None = None) -> SliceParams:
    """The ``slice`` section of ``path`` as :class:`SliceParams`."""
    return from_mapping(SliceParams, load_yaml(path).get("slice"), "slice")


def mpc_params(path: str | Path | None = None) -> MPCParams:
    """The ``mpc`` section of ``path`` as :class:`MPCParams` (``lmpc``, ``walks`` and their pushes typed too)."""
    return from_mapping(MPCParams, load_yaml(path).get("mpc"), "mpc")


def as_dict(params: Any) -> dict[str, Any]:
    """A dataclass of params as a plain dict (for JSON and HDF5 attributes)."""
    return dataclasses.asdict(params)
