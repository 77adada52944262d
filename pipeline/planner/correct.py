"""Online footstep correction, the paper's Fig. 4 analogue: a hand-guided reference asks for a landing at every
step; a landing the model rejects is corrected to the accepted one closest to it on the segment toward the closest
accepted nominal landing (a small lattice near a step in place, asked nearest first, or answered beforehand:
below), found by bisection on the model to 1 cm, then moved 3 cm back toward the nominal landing; all of it in one
compiled call.

The nominal landings' answers depend on the swing start alone, which a controller knows one step ahead (the next
step swings the current support foot, seen from the current landing): :func:`prepare_start` asks them all in one
batch beforehand, and a decision from a prepared start asks only the step, the bisection and the back-off,
choosing the same step to the bit. That is 2 + ceil(log2(L / 1 cm)) queries for a segment of length L: 9 at most
in the scripted walks, where the turning walk's slowest decision asks 27 in full. Each step then costs a batch of
every nominal landing (140 with yaw, 28 without), even when the desired landing is accepted at once.

With a turning-step model (6-D: the soles' yaws) the landing's yaw is corrected too: the nominal landings are the
lattice at five yaws, and distances along the landing's yaw count :func:`yaw_length` m per rad, the model box's
forward range over its yaw range (Talos's yaw box: 0.9 m over 0.8 rad, 1.125 m/rad), so that 1 cm of the
bisection is about 0.009 rad and the 3 cm back-off about 0.027 rad of yaw.

The scripted reference (:func:`guided_reference`) is a velocity of the hand over time, in the stance's heading
frame (forward, leftward m/s, and a yaw rate rad/s): walk forward, step sideways, then sudden pulls that ask for
strides the robot cannot make; with ``turn`` also a turn in place, a curve and a sudden twist. Each step lasts one
step period; the desired landing puts the swing sole where the stance (soles ``stance_width`` apart, both at the
stance's heading) would be after the hand moved for two step periods (a step moves the feet's midpoint by half the
swing sole's displacement).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numba
import numpy as np

from pipeline import validation
from pipeline.angles import mean_yaw, wrap
from pipeline.gait.footsteps import relative_step, world_pose
from pipeline.model.evaluator import unpack_kernel, value_one
from pipeline.planner.astar import LEFT, RIGHT, Plan, acceptance_threshold, check_talos_model

NOMINAL_LANDINGS = np.array([(x, y) for x in np.arange(-0.10, 0.201, 0.05) for y in (0.15, 0.20, 0.25, 0.30)])
"""Landings (x_e, y_e) relative to the support sole, m, that a correction falls back toward (near a step in place)."""
NOMINAL_YAWS = (-0.3, -0.15, 0.0, 0.15, 0.3)
"""Landing yaws relative to the support sole, rad, of the nominal landings of a turning-step model (inside the
release's +-0.4 rad)."""
NOMINAL_TURNING_LANDINGS = np.array([(x, y, yaw) for x, y in NOMINAL_LANDINGS for yaw in NOMINAL_YAWS])
"""Landings (x_e, y_e, theta_e) (m, m, rad) a turning-step model's correction falls back toward."""


RESOLUTION = 0.01
"""m: the bisection stops when the interval between the accepted and the rejected landing is this short (the
back-off below moves three times as far)."""
BACKOFF = 0.03
"""m: a corrected landing is moved this far back from the model's frontier toward the nominal one. The bisection
lands on the model's own frontier, where its errors are (a corrected step of the guided walk had f = -0.0003
without it)."""


def correct_step(model, step: np.ndarray, nominal_landings: np.ndarray | None = None,
                 resolution: float = RESOLUTION, conservative: bool = True,
                 backoff: float = BACKOFF, prepared: PreparedStart | None = None) -> tuple[np.ndarray, float, int]:
    """The step itself if the model accepts it; else, among ``nominal_landings`` from the same swing start, the
    accepted one closest to the desired landing (asked nearest first, up to the first accepted), and from it the
    accepted step closest to the desired one on the segment between them, to ``resolution`` m, then ``backoff``
    m back toward the nominal landing (if that point is accepted too). Returns (step, its f_hat, model queries).

    ``prepared``: the nominal landings already asked from this step's swing start (:func:`prepare_start`, made
    before the desired landing is known, e.g. while the previous step is walked): the decision then asks only the
    step, the bisection and the back-off, and chooses the same step to the bit. Its swing start must equal this
    step's, coordinate by coordinate (0.0 and -0.0 count as equal: the model answers them alike), its model and
    operating point must be this call's, and ``nominal_landings`` left to it (``ValueError`` otherwise); the
    queries returned count the decision's own only.

    A step is (x_s, y_s, x_e, y_e) (4,) for a model of the 4-D step space, (x_s, y_s, theta_s, x_e, y_e, theta_e)
    (6,) for a turning-step model; ``nominal_landings`` (k, 2) landings (x_e, y_e), or (k, 3) (x_e, y_e,
    theta_e) for a turning-step model (default :data:`NOMINAL_LANDINGS`, :data:`NOMINAL_TURNING_LANDINGS`); a yaw
    counts :func:`yaw_length` m per rad in the distances. A rejected step is corrected in one compiled call
    (:func:`_correct` over the evaluator's tables, ``Evaluator.packed_kernel``): no Python between the queries.
    ``ValueError`` if no nominal landing is accepted."""
    threshold = acceptance_threshold(model, conservative)
    dim = model.dim
    if not (type(step) is np.ndarray and step.dtype == np.float64 and step.flags.c_contiguous):
        step = np.ascontiguousarray(step, dtype=np.float64)
    if step.shape != (dim,):
        names = "x_s, y_s, x_e, y_e" if dim == 4 else "x_s, y_s, theta_s, x_e, y_e, theta_e"
        raise ValueError(f"a step to correct with this model is {dim} numbers ({names}), got shape {step.shape}")
    if nominal_landings is None:  # the module's own landings need no check
        nominal_landings = NOMINAL_LANDINGS if dim == 4 else NOMINAL_TURNING_LANDINGS
        if not (resolution is RESOLUTION and backoff is BACKOFF):  # the defaults need none either
            resolution = validation.positive("resolution", resolution)
            backoff = validation.non_negative("backoff", backoff)
    else:
        if prepared is not None:
            raise ValueError("nominal_landings comes from the prepared start: give one or the other")
        resolution, backoff, nominal_landings = _checked(resolution, backoff, nominal_landings, dim // 2)
    answers = _NOT_PREPARED
    if prepared is not None:
        if not isinstance(prepared, PreparedStart):
            raise ValueError(f"prepared must be a PreparedStart (prepare_start), got {type(prepared).__name__}")
        if prepared.model is not model or prepared.checksum != model.checksum or prepared.threshold != threshold:
            raise ValueError("prepared for another model or operating point (prepare_start with this model and "
                             "conservative setting)")
        nominal_landings, answers = prepared.kernel_arguments
        if answers.shape != (nominal_landings.shape[0] + dim // 2,):
            raise ValueError("a PreparedStart whose answers do not match its landings (make it with prepare_start)")
    chosen = np.empty(dim)
    value, queries = _correct(step, nominal_landings, answers, chosen, resolution, backoff, threshold,
                              *model.packed_kernel)
    if queries == 1:
        return step, value, 1
    if queries == NOT_FINITE:
        raise ValueError("a step to correct must be finite numbers")
    if queries == OTHER_START:
        raise ValueError(f"prepared from the swing start {prepared.start.tolist()}, not this step's "
                         f"{step[:dim // 2].tolist()}")
    if queries == NO_NOMINAL:
        raise ValueError(f"no nominal landing is accepted from the swing start {step[:dim // 2].tolist()}: nothing "
                         "to correct toward")
    return chosen, value, queries


def yaw_length(model) -> float:
    """m per rad: how much a landing yaw counts in a correction's distances, the model box's forward landing range
    over its landing yaw range (a turning-step model; Talos's yaw release: 1.125 m/rad). :func:`_correct` computes
    the same ratio from the evaluator's box."""
    lower, upper = np.asarray(model.lower, dtype=np.float64), np.asarray(model.upper, dtype=np.float64)
    if lower.size != 6:
        raise ValueError("a yaw length needs a turning-step model (6-D: x_s, y_s, theta_s, x_e, y_e, theta_e)")
    return float((upper[3] - lower[3]) / (upper[5] - lower[5]))


NOT_FINITE, NO_NOMINAL, OTHER_START = -2, -1, -3
"""The query counts :func:`_correct` returns for a non-finite step, when no nominal landing is accepted, and for a
prepared start that is not the step's."""
_NOT_PREPARED = np.empty(0)
""":func:`_correct`'s answers when the nominal landings are to be asked in the decision itself."""


@dataclass(frozen=True, eq=False)
class PreparedStart:
    """The model's answers at every nominal landing from one swing start (:func:`prepare_start`): what a correction
    from that start asks before the desired landing matters. ``start`` (h,) the swing start (x_s, y_s) m, or
    (x_s, y_s, theta_s) m and rad for a turning-step model; ``landings`` (k, h) the nominal landings; ``values``
    (k,) f_hat at each landing from the start, in their order (all three read-only views of the preparation's own
    copies: a caller's array changed afterwards does not change them); ``threshold`` the operating point they are
    judged at; ``model`` the evaluator asked and ``checksum`` its file's."""

    start: np.ndarray
    landings: np.ndarray
    values: np.ndarray
    threshold: float
    model: object
    checksum: str
    kernel_arguments: tuple[np.ndarray, np.ndarray] = field(repr=False)
    """(landings (k, h), answers (h + k,): the start, then ``values``), the writable buffers behind the views, as
    :func:`_correct` takes them."""


def prepare_start(model, start, nominal_landings: np.ndarray | None = None,
                  conservative: bool = True) -> PreparedStart:
    """Ask the model at every nominal landing from the swing start ``start`` (h,) (x_s, y_s) m, or (x_s, y_s,
    theta_s) m and rad for a turning-step model, in one batch (:meth:`Evaluator.predict`, the same bits as the
    decision's own queries), for :func:`correct_step`'s ``prepared``.

    The next step's swing start is known as soon as the current step is chosen (the swing foot of the next step is
    the current support foot, seen from the current landing), so a controller that keeps it can prepare it while
    the current step is walked; a decision, when the desired landing comes, then asks only the step, the
    bisection and the back-off. A start measured or re-planned afterwards (another start, to the bit) needs a new
    preparation: :func:`correct_step` refuses the old one."""
    threshold = acceptance_threshold(model, conservative)
    dim = model.dim
    h = dim // 2
    names = "x_s, y_s" if h == 2 else "x_s, y_s, theta_s"
    try:
        start = np.array(start, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"a swing start for this model is {h} numbers ({names})") from None
    if start.shape != (h,):
        raise ValueError(f"a swing start for this model is {h} numbers ({names}), got shape {start.shape}")
    if not np.all(np.isfinite(start)):
        raise ValueError(f"a swing start must be finite numbers, got {start.tolist()}")
    if nominal_landings is None:
        landings = (NOMINAL_LANDINGS if dim == 4 else NOMINAL_TURNING_LANDINGS).copy()
    else:
        landings = np.array(_checked(RESOLUTION, BACKOFF, nominal_landings, h)[2])  # a copy
    points = np.empty((landings.shape[0], dim))
    points[:, :h], points[:, h:] = start, landings
    answers = np.concatenate([start, model.predict(points)])
    views = [landings.view(), answers[:h].view(), answers[h:].view()]
    for v in views:
        v.flags.writeable = False
    return PreparedStart(views[1], views[0], views[2], threshold, model, model.checksum, (landings, answers))


def _checked(resolution, backoff, nominal_landings, width: int = 2) -> tuple[float, float, np.ndarray]:
    """The correction's settings, checked: resolution (m, > 0), backoff (m, >= 0), nominal landings (k, width)
    finite."""
    resolution = validation.positive("resolution", resolution)
    backoff = validation.non_negative("backoff", backoff)
    names = "(x_e, y_e), m" if width == 2 else "(x_e, y_e, theta_e), m and rad"
    try:
        landings = np.ascontiguousarray(nominal_landings, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"nominal_landings must be a (k, {width}) array of landings {names}") from None
    if landings.ndim != 2 or landings.shape[1] != width or landings.shape[0] == 0 or \
            not np.all(np.isfinite(landings)):
        raise ValueError(f"nominal_landings must be a non-empty (k, {width}) array of finite landings {names}; got "
                         f"shape {landings.shape}")
    return resolution, backoff, landings


MAX_HALVINGS = 60
"""The bisection halves the segment at most this often (2^-60 of it), whatever the resolution asked."""


@numba.njit(cache=True, inline="always")
def _squared_distance(a, b, offset, yaw_weight):  # pragma: no cover - compiled
    """The squared distance between a landing ``a`` (h,) and ``b[offset:offset + h]``, m^2, a yaw (the third
    coordinate when h = 3) counting ``yaw_weight`` m per rad."""
    acc = 0.0
    for j in range(a.size):
        difference = (a[j] - b[offset + j]) * (yaw_weight if j == 2 else 1.0)
        acc += difference * difference
    return acc


@numba.njit(cache=True)
def _correct(step, nominal_landings, answers, chosen, resolution, backoff, threshold, floats, ints, table):
    # pragma: no cover - compiled
    """The decision on ``step`` (2h,): the step if accepted (1 query); else the nominal landings (k, h) asked
    nearest to the desired landing (``step[h:]``; a yaw counts :func:`yaw_length` m per rad, from the box
    ``kernel[0]``) first (ties: in their order), so that the first accepted is the closest, then the bisection and
    the back-off, the chosen step written into ``chosen`` (2h,). ``answers`` (h + k,): a prepared start
    (:class:`PreparedStart`), its swing start then f_hat at each nominal landing, read instead of asked (the
    closest accepted is then the same landing: the smallest distance among the accepted, the first on a tie); or
    empty. Returns (f_hat of the chosen step, the number of queries (the step's own included)); the number is
    :data:`NO_NOMINAL` when no nominal landing is accepted, :data:`NOT_FINITE` for a non-finite step,
    :data:`OTHER_START` when ``answers`` are of another swing start, and ``chosen`` is left as it was when the step
    is accepted or neither is found. The evaluator's tables come packed (``Evaluator.packed_kernel``) and the
    chosen step goes into an array of the caller's: a call from Python costs about 0.5 us per array passed and
    ~1.5 us per array returned."""
    kernel = unpack_kernel(floats, ints, table)
    h = nominal_landings.shape[1]
    k = nominal_landings.shape[0]
    for j in range(step.size):
        if not np.isfinite(step[j]):
            return np.nan, NOT_FINITE
    prepared = answers.size == h + k
    if prepared:
        for j in range(h):
            if answers[j] != step[j]:
                return np.nan, OTHER_START
    value = value_one(step, *kernel)
    if value > threshold:  # kept: one query, no more work
        return value, 1
    box = kernel[0]
    yaw_weight = (box[1, 3] - box[0, 3]) / (box[1, 5] - box[0, 5]) if h == 3 else 1.0
    distance = np.empty(k)
    for i in range(k):
        distance[i] = _squared_distance(nominal_landings[i], step, h, yaw_weight)
    trial = step.copy()
    pick, nominal_value, landing = -1, 0.0, -1
    if prepared:  # no queries: the accepted landing of smallest distance, the first on a tie (a stable order's)
        for i in range(k):
            if answers[h + i] > threshold and (landing < 0 or distance[i] < distance[landing]):
                landing = i
        if landing >= 0:
            pick, nominal_value = -1, answers[h + landing]
    else:
        order = np.argsort(distance, kind="mergesort")  # stable
        for rank in range(k):
            i = order[rank]
            trial[h:] = nominal_landings[i]
            v = value_one(trial, *kernel)
            if v > threshold:
                pick, nominal_value, landing = rank, v, i
                break
    if landing < 0:
        return np.nan, NO_NOMINAL
    nominal = step.copy()
    nominal[h:] = nominal_landings[landing]
    chosen[:] = nominal
    best_value = nominal_value
    length = math.sqrt(_squared_distance(nominal[h:], step, h, yaw_weight))
    lo, hi = 0.0, 1.0  # t = 0: nominal (accepted), 1: rejected
    asked = 0
    while (hi - lo) * length > resolution and asked < MAX_HALVINGS:
        t = 0.5 * (lo + hi)
        if t == lo or t == hi:  # the interval cannot shrink any more
            break
        asked += 1
        for j in range(step.size):
            trial[j] = nominal[j] + t * (step[j] - nominal[j])
        v = value_one(trial, *kernel)
        if v > threshold:
            lo, best_value = t, v
            chosen[:] = trial
        else:
            hi = t
    back = max(0.0, lo - backoff / length) if length > 0 else 0.0
    for j in range(step.size):
        trial[j] = nominal[j] + back * (step[j] - nominal[j])
    v = value_one(trial, *kernel)
    if v > threshold:
        best_value = v
        chosen[:] = trial
    return best_value, 3 + pick + asked  # a prepared start: pick = -1, the step, the halvings and the back-off


def guided_reference(duration: float | None = None, period: float = 0.88,
                     turn: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The scripted hand: (times (s,), velocity (s, 3)) at each step, the velocity in the stance's heading frame
    (forward m/s, leftward m/s, yaw rate rad/s).

    Without ``turn`` (15 s by default): walk forward at 0.2 m/s, step left at 0.15 m/s, a sudden pull forward at
    0.7 m/s, one to the right at 0.5 m/s, then forward at 0.25 m/s. With ``turn`` (a turning-step model; 20 s):
    forward at 0.2 m/s, left at 0.15 m/s, a turn in place to the left at 0.35 rad/s (the stance asked to turn 0.62
    rad in two steps), a pull forward at 0.7 m/s, one to the right at 0.5 m/s, a curve (0.25 m/s, -0.25 rad/s),
    then a sudden twist in place to the right at 0.9 rad/s."""
    duration = (20.0 if turn else 15.0) if duration is None else validation.positive("duration", duration)
    t = np.arange(0.0, duration, validation.positive("period", period))
    v = np.zeros((t.size, 3))
    if not turn:
        v[t < 4.0] = [0.2, 0.0, 0.0]
        v[(t >= 4.0) & (t < 7.0)] = [0.0, 0.15, 0.0]
        v[(t >= 7.0) & (t < 8.6)] = [0.7, 0.0, 0.0]
        v[(t >= 8.6) & (t < 10.2)] = [0.0, -0.5, 0.0]
        v[t >= 10.2] = [0.25, 0.0, 0.0]
        return t, v
    schedule = ((0.0, [0.2, 0.0, 0.0]), (3.5, [0.0, 0.15, 0.0]), (6.0, [0.0, 0.0, 0.35]), (9.5, [0.7, 0.0, 0.0]),
                (11.1, [0.0, -0.5, 0.0]), (12.7, [0.25, 0.0, -0.25]), (17.0, [0.0, 0.0, -0.9]))
    for start, velocity in schedule:
        v[t >= start] = velocity
    return t, v


@dataclass
class Correction:
    """A guided walk: ``desired`` and ``executed`` (s, 2) landings (world, m) and their yaws ``desired_yaw``,
    ``executed_yaw`` (s,) rad, the executed steps as a :class:`pipeline.planner.astar.Plan` (``plan``),
    ``corrected`` (s,) bool, ``decision_us`` (s,) time per decision, µs, ``queries`` (s,) model queries per decision,
    ``requested`` (s, d) the desired steps in the model's frame (x_s, y_s, x_e, y_e, m, or with a turning-step
    model x_s, y_s, theta_s, x_e, y_e, theta_e, m and rad; a right-foot step mirrored), as :func:`correct_step` was
    asked; ``prepare_us`` (s,) the time to prepare each decision's swing start (:func:`prepare_start`, before its
    desired landing is known), µs, 0 where the walk did not prepare."""

    desired: np.ndarray
    executed: np.ndarray
    plan: Plan
    corrected: np.ndarray
    decision_us: np.ndarray
    queries: np.ndarray
    requested: np.ndarray
    desired_yaw: np.ndarray
    executed_yaw: np.ndarray
    prepare_us: np.ndarray


MAX_TURN_ASKED = math.pi / 2
"""rad: the most the guided walk's desired stance turns from the current heading (a hand turning faster is clamped
to it; the model's +-0.4 rad per step corrects it further)."""


def guided_walk(model, velocity: np.ndarray, period: float = 0.88, stance_width: float = 0.17,
                resolution: float = RESOLUTION, conservative: bool = True, prepare: bool = True) -> Correction:
    """Walk the hand's ``velocity`` (s, 3) (forward m/s, leftward m/s, yaw rate rad/s in the stance's heading
    frame; (s, 2): no yaw rate), one step per entry, alternating feet (left first), correcting every desired
    landing the model rejects (:func:`correct_step`). A yaw rate needs a turning-step model; the desired stance
    turns at most :data:`MAX_TURN_ASKED` from the current heading. Yaws are wrapped to [-pi, pi).

    ``prepare``: each step's swing start is prepared (:func:`prepare_start`, timed apart in ``prepare_us``) once
    the step before it is chosen, before the hand's desired landing is read, as a controller would while that step
    is walked; a decision then asks only the step, the bisection and the back-off. The executed steps are the same
    to the bit either way."""
    dim = int(np.asarray(getattr(model, "lower", np.zeros(0))).size)
    if dim not in (4, 6):
        raise ValueError("the online correction needs a model of the step space (4-D, or 6-D with the soles' yaws)")
    check_talos_model(model)
    velocity = np.asarray(velocity, dtype=np.float64)
    if velocity.ndim != 2 or velocity.shape[1] not in (2, 3) or not np.all(np.isfinite(velocity)):
        raise ValueError(f"velocity must be a finite (s, 2) or (s, 3) array, got shape {velocity.shape}")
    if velocity.shape[1] == 2:
        velocity = np.c_[velocity, np.zeros(len(velocity))]
    if dim == 4 and np.any(velocity[:, 2] != 0):
        raise ValueError("a reference that turns (a yaw rate) needs a turning-step model (6-D); this model has no yaw")
    validation.positive("period", period)
    if resolution is not RESOLUTION:
        resolution = validation.positive("resolution", resolution)
    position = [0, 1, 3, 4] if dim == 4 else slice(None)  # a 4-D model's step: the turning step without yaws
    feet = np.array([[0.0, stance_width, 0.0], [0.0, 0.0, 0.0]])  # (left, right) sole poses (x, y, yaw)
    history, swing_of, steps, values, requested = [feet.copy()], [], [], [], []
    desired_all, executed_all, corrected, times, queries, prepare_times = [], [], [], [], [], []
    swing = LEFT
    model.warm()  # the compiled kernels loaded before the first timed decision, then a corrected step's own
    h = dim // 2
    stride = np.array([0.0, stance_width, 0.0, 2.0, stance_width, 0.0])[position]  # a 2 m stride: corrected
    correct_step(model, stride, None, resolution, conservative,
                 prepared=prepare_start(model, stride[:h], conservative=conservative) if prepare else None)
    for v in velocity:
        support = feet[1 - swing]
        name = "left" if swing == LEFT else "right"
        prepared = None
        if prepare:  # known once the previous step is chosen: the swing start, with no landing yet
            t0 = time.perf_counter()
            prepared = prepare_start(model, relative_step(support, feet[swing], feet[swing], swing=name)[position][:h],
                                     conservative=conservative)
            prepare_times.append(1e6 * (time.perf_counter() - t0))
        else:
            prepare_times.append(0.0)
        side = 1.0 if swing == LEFT else -1.0
        heading = mean_yaw(feet[0, 2], feet[1, 2])  # the stance's
        c, s = math.cos(heading), math.sin(heading)
        mid_goal = feet[:, :2].mean(axis=0) + 2 * period * np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])
        # where the hand takes the stance in two steps, at most a quarter turn away (a faster hand would ask for a
        # turn past half a turn relative to the support, which reads as a turn the other way)
        goal_heading = heading + min(MAX_TURN_ASKED, max(-MAX_TURN_ASKED, 2 * period * v[2]))
        offset = side * stance_width / 2
        desired = np.array([mid_goal[0] - math.sin(goal_heading) * offset,
                            mid_goal[1] + math.cos(goal_heading) * offset, float(wrap(goal_heading))])
        step = relative_step(support, feet[swing], desired, swing=name)[position]
        requested.append(step)
        t0 = time.perf_counter()
        chosen, value, asked = correct_step(model, step, None, resolution, conservative, prepared=prepared)
        times.append(1e6 * (time.perf_counter() - t0))
        landing = world_pose(support, chosen[3:] if dim == 6 else np.r_[chosen[2:], 0.0], swing=name)
        corrected.append(bool(not np.array_equal(chosen, step)))
        desired_all.append(desired)
        executed_all.append(landing)
        queries.append(asked)
        feet = feet.copy()
        feet[swing] = landing
        history.append(feet.copy())
        swing_of.append(swing)
        steps.append(chosen)
        values.append(value)
        swing = RIGHT if swing == LEFT else LEFT
    poses = np.array(history)
    plan = Plan(feet=poses[:, :, :2], swing=np.array(swing_of, dtype=int), steps=np.array(steps).reshape(-1, dim),
                f_hat=np.array(values), reached=True, reason="", expansions=0, checks=int(np.sum(queries)),
                seconds=float(np.sum(times)) * 1e-6, goal=tuple(poses[-1, :, :2].mean(axis=0).tolist()),
                yaw=poses[:, :, 2] if dim == 6 else None)
    desired_all, executed_all = np.array(desired_all).reshape(-1, 3), np.array(executed_all).reshape(-1, 3)
    return Correction(desired_all[:, :2], executed_all[:, :2], plan, np.array(corrected), np.array(times),
                      np.array(queries), np.array(requested).reshape(-1, dim), desired_all[:, 2],
                      executed_all[:, 2], np.array(prepare_times))
