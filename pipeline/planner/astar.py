"""Weighted A* over footstep transitions checked by the footstep model.

A state is the two sole positions (m, world frame, both soles at yaw 0: the 4-D model has no turning steps) and
the foot that swings next. Expanding a state tries every landing of a lattice relative to the support sole, in one
batch through the evaluator: a landing is kept if the model accepts the transition (swing start, landing) in the
support-sole frame (the conservative operating point by default) and if the landing sole's rectangle overlaps no
forbidden ground rectangle. The model describes the left sole swinging over the right one; a right-sole step is
its mirror image (y -> -y), the robot being left-right symmetric.

Cost: one per step plus half the distance the swing sole travels (m); heuristic: the distance from the feet's
midpoint to the goal around the obstacles (Dijkstra on a ``grid`` m grid, 8-connected, obstacles grown by the
sole's half extent; :func:`goal_distance`) over the most a step moves the midpoint (half the lattice's longest
landing offset), times ``weight`` (weighted A*: a plan at most ``weight`` times the cheapest if the heuristic
were admissible, found with far fewer expansions). The search stops at the goal (midpoint within
``goal_tolerance``), or with a reason: no transition leads on, or the node budget is spent.

A turning-step model (6-D) turns the soles: the lattice's landings also turn by up to ``max_turn`` steps of
``yaw_step`` rad relative to the support sole, toward the goal yaw if one is given, once the feet are within
``blend`` m of the goal (a sole never turns away from it; farther away, or without a goal yaw, the soles keep yaw
0), the heuristic adding the turn still to make; the compiled search is :mod:`pipeline.planner.search_turning`.
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass, field

import numpy as np

from pipeline import validation
from pipeline.angles import wrap
from pipeline.planner.search import LEFT, RIGHT, field_many, search

__all__ = ["LEFT", "RIGHT", "DistanceField", "Obstacle", "Plan", "PlannerParams", "acceptance_threshold",
           "goal_distance", "plan"]

MAX_GRID_SIDE = 2000
"""Cells per side of the heuristic's distance field at most (100 m at 5 cm)."""


@dataclass(frozen=True)
class Obstacle:
    """A forbidden ground rectangle [xmin, xmax] x [ymin, ymax], m, world frame."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    def __post_init__(self) -> None:
        for name in ("xmin", "ymin", "xmax", "ymax"):
            validation.finite(name, getattr(self, name))
        if not (self.xmin < self.xmax and self.ymin < self.ymax):
            raise ValueError(f"an obstacle needs xmin < xmax and ymin < ymax, got {self}")


@dataclass(frozen=True)
class PlannerParams:
    """Lattice and search settings (m)."""

    forward: tuple[float, float, float] = (-0.20, 0.40, 0.05)
    """Landing x relative to the support sole: from, to, step."""
    lateral: tuple[float, float, float] = (0.15, 0.45, 0.05)
    """Landing |y| relative to the support sole (on the swing foot's side): from, to, step."""
    sole_x: tuple[float, float] = (-0.108, 0.097)
    """Sole rectangle along x around the sole frame (Talos, as params [oracle].sole_x)."""
    sole_y: tuple[float, float] = (-0.062, 0.062)
    weight: float = 2.0
    goal_tolerance: float = 0.10
    max_expansions: int = 20_000
    grid: float = 0.05
    """Cell of the heuristic's distance field, m."""
    conservative: bool = True
    """Accept a transition at the model's conservative operating point (if it has one)."""
    yaw_step: float = 0.15
    """rad: a turning-step model's plan turns a landing by multiples of this relative to the support sole..."""
    max_turn: int = 2
    """...up to this many each way (0.3 rad: inside the yaw release's +-0.4 rad)."""
    turn_weight: float = 0.2
    """Cost per rad a swing sole turns (a step costs 1), so that a plan turns only where it helps."""
    yaw_tolerance: float = 0.15
    """rad: how close the stance's heading (the soles' mean yaw) must come to a goal yaw, when one is given."""
    blend: float = 1.0
    """m: a turning plan's soles keep the start's heading until the feet's midpoint is this close to the goal
    (along the heuristic's distance field), then turn toward the goal yaw."""

    def __post_init__(self) -> None:
        for name in ("forward", "lateral"):
            lo, hi, step = getattr(self, name)
            if not (lo <= hi and step > 0):
                raise ValueError(f"{name} must be (from <= to, step > 0), got {getattr(self, name)}")
        validation.positive("weight", self.weight)
        validation.positive("goal_tolerance", self.goal_tolerance)
        validation.positive_int("max_expansions", self.max_expansions)
        validation.positive("yaw_step", self.yaw_step)
        validation.non_negative("turn_weight", self.turn_weight)
        validation.positive("yaw_tolerance", self.yaw_tolerance)
        validation.non_negative("blend", self.blend)
        if isinstance(self.max_turn, bool) or not isinstance(self.max_turn, numbers.Integral) or self.max_turn < 0:
            raise ValueError(f"max_turn must be a whole number >= 0, got {self.max_turn!r}")
        object.__setattr__(self, "max_turn", int(self.max_turn))

    def landings(self) -> np.ndarray:
        """(k, 2) landing offsets (dx, |dy|) of the lattice, m."""
        fx = np.arange(self.forward[0], self.forward[1] + 1e-9, self.forward[2])
        fy = np.arange(self.lateral[0], self.lateral[1] + 1e-9, self.lateral[2])
        return np.array([(x, y) for x in fx for y in fy])

    def turning_landings(self) -> np.ndarray:
        """(k, 3) landing offsets (dx, |dy| m, yaw steps) of a turning-step model's lattice."""
        turns = range(-self.max_turn, self.max_turn + 1)
        return np.array([(x, y, float(k)) for x, y in self.landings() for k in turns])


@dataclass
class Plan:
    """The result of :func:`plan`.

    ``feet``: (s + 1, 2, 2) the (left, right) sole positions after each step (row 0: the start), m; ``swing``: (s,)
    the foot that moved at each step (0 left, 1 right); ``steps``: (s, 4) each transition in the model's frame (x_s,
    y_s, x_e, y_e: swing start and landing in the support-sole frame, mirrored for right-foot steps; (s, 6) with the
    yaws theta_s, theta_e for a turning-step model, and ``yaw`` the soles' yaws); ``f_hat``:
    (s,) the model's value of each; ``reached``: whether the goal was reached, else ``reason``; ``expansions``,
    ``checks`` (transitions asked to the model) and ``seconds``.
    """

    feet: np.ndarray
    swing: np.ndarray
    steps: np.ndarray
    f_hat: np.ndarray
    reached: bool
    reason: str
    expansions: int
    checks: int
    seconds: float
    goal: tuple[float, float] = (0.0, 0.0)
    obstacles: list[Obstacle] = field(default_factory=list)
    yaw: np.ndarray | None = None
    """(s + 1, 2) the (left, right) soles' yaws after each step, rad in [-pi, pi) (a turning-step model's plan);
    None: all 0."""
    goal_yaw: float | None = None
    """The heading the stance had to end with, rad wrapped to [-pi, pi) (None: none asked)."""

    @property
    def sole_yaw(self) -> np.ndarray:
        """(s + 1, 2) the soles' yaws after each step, rad (zeros when the plan does not turn)."""
        return np.zeros(self.feet.shape[:2]) if self.yaw is None else self.yaw

    @property
    def checks_per_second(self) -> float:
        return self.checks / self.seconds if self.seconds > 0 else 0.0


def check_talos_model(model) -> None:
    """``ValueError`` for a model of another robot than Talos: the planner and the correction take Talos's stance,
    check the steps with Talos's true f and walk them with its walking MPC."""
    robot = getattr(model, "header", {}).get("robot", "talos")
    if robot != "talos":
        raise ValueError(f"the planner walks Talos (its stance, its true f, its walking MPC); this is a model of "
                         f"{robot}")


def acceptance_threshold(model, conservative: bool) -> float:
    """The f_hat a step must exceed: the model's conservative operating point if asked and the model has one, else
    its default threshold."""
    cons = getattr(model, "conservative_threshold", None)
    return float(cons) if conservative and cons is not None and math.isfinite(cons) else float(model.threshold)


def _overlaps(centers: np.ndarray, prm: PlannerParams, obstacles: list[Obstacle]) -> np.ndarray:
    """(k,) whether the sole rectangle at each center (k, 2) overlaps any obstacle."""
    return _sole_overlaps(centers, _grown(obstacles, prm))


def _grown(obstacles: list[Obstacle], prm: PlannerParams) -> np.ndarray:
    """(4, o) the obstacles' x and y bounds grown by the sole rectangle: a sole centre strictly inside overlaps."""
    return np.array([[ob.xmin - prm.sole_x[1], ob.xmax - prm.sole_x[0], ob.ymin - prm.sole_y[1],
                      ob.ymax - prm.sole_y[0]] for ob in obstacles]).reshape(-1, 4).T


def _sole_overlaps(centers: np.ndarray, grown: np.ndarray) -> np.ndarray:
    """(k,) :func:`_overlaps` with the grown bounds of :func:`_grown`, all obstacles in one broadcast."""
    x, y = centers[:, :1], centers[:, 1:2]
    return ((x > grown[0]) & (x < grown[1]) & (y > grown[2]) & (y < grown[3])).any(axis=1)


@dataclass(frozen=True)
class DistanceField:
    """Distance to the goal around the obstacles (m) on a grid: ``distance`` (nx, ny) from ``origin`` (2,) by
    ``cell`` m; inf in grown obstacles and cells cut off from the goal."""

    origin: np.ndarray
    cell: float
    distance: np.ndarray

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        """The distance at points xy (k, 2) (the nearest cell; clipped to the grid), m: the search's own lookup."""
        return field_many(np.ascontiguousarray(xy, dtype=np.float64), np.asarray(self.origin, dtype=np.float64),
                          float(self.cell), np.ascontiguousarray(self.distance, dtype=np.float64))


def goal_distance(goal: np.ndarray, points: np.ndarray, obstacles: list[Obstacle], cell: float, grow: float,
                  margin: float = 1.0) -> DistanceField:
    """The :class:`DistanceField` of ``goal`` over the box around ``points`` (k, 2), the goal and the obstacles
    (plus ``margin``), obstacles grown by ``grow`` (m), by Dijkstra on the 8-connected grid (scipy, compiled)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    corners = [points, goal[None, :]] + [np.array([[o.xmin, o.ymin], [o.xmax, o.ymax]]) for o in obstacles]
    lo, hi = np.min(np.vstack(corners), axis=0) - margin, np.max(np.vstack(corners), axis=0) + margin
    extent = (hi - lo) / cell
    if not np.all(extent < MAX_GRID_SIDE):
        raise ValueError(f"the start, goal and obstacles span {float(np.max(hi - lo)):.4g} m: the planner's "
                         f"distance field covers at most {MAX_GRID_SIDE * cell:g} m at {cell:g} m cells")
    shape = tuple(np.ceil(extent).astype(int) + 1)
    gx, gy = np.meshgrid(lo[0] + cell * np.arange(shape[0]), lo[1] + cell * np.arange(shape[1]), indexing="ij")
    blocked = np.zeros(shape, dtype=bool)
    for o in obstacles:
        blocked |= (gx > o.xmin - grow) & (gx < o.xmax + grow) & (gy > o.ymin - grow) & (gy < o.ymax + grow)
    index = np.arange(blocked.size).reshape(shape)
    rows, cols, weights = [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = index[max(0, -dx): shape[0] - max(0, dx), max(0, -dy): shape[1] - max(0, dy)]
        b = index[max(0, dx): shape[0] + min(0, dx) or None, max(0, dy): shape[1] + min(0, dy) or None]
        free = ~blocked.ravel()[a.ravel()] & ~blocked.ravel()[b.ravel()]
        rows.append(a.ravel()[free])
        cols.append(b.ravel()[free])
        weights.append(np.full(int(free.sum()), cell * float(np.hypot(dx, dy))))
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(blocked.size, blocked.size)).tocsr()
    g = np.clip(np.round((goal - lo) / cell).astype(int), 0, np.array(shape) - 1)
    distance = dijkstra(graph, directed=False, indices=int(index[g[0], g[1]]))
    return DistanceField(lo, cell, distance.reshape(shape))


def plan(model, start: tuple[float, float] = (0.0, 0.085), goal: tuple[float, float] = (3.0, 0.085),
         obstacles: list[Obstacle] | None = None, params: PlannerParams | None = None,
         stance_width: float = 0.17, goal_yaw: float | None = None) -> Plan:
    """Plan footsteps from standing with the feet's midpoint at ``start`` (soles ``stance_width`` apart along y,
    yaw 0) to a midpoint within ``params.goal_tolerance`` of ``goal``, around ``obstacles``; ``model``: an
    :class:`pipeline.model.Evaluator` of the 4-D step space, or of the 6-D one with the soles' yaws (the plan then
    turns the soles: :mod:`pipeline.planner.search_turning`; ``goal_yaw`` rad, if given, is the heading the stance
    must end with, within ``params.yaw_tolerance``). ``ValueError`` for a goal or start inside an obstacle, a model
    of another dimension, or a goal yaw with a 4-D model."""
    prm = params or PlannerParams()
    obstacles = list(obstacles or [])
    dim = int(np.asarray(getattr(model, "lower", np.zeros(0))).size)
    if dim not in (4, 6):
        raise ValueError("the planner needs a model of the step space (4-D x_s, y_s, x_e, y_e, or 6-D with the "
                         "soles' yaws)")
    check_talos_model(model)
    if goal_yaw is not None:
        if dim == 4:
            raise ValueError("a goal yaw needs a turning-step model (6-D); this model's soles stay at yaw 0")
        if prm.max_turn == 0:
            raise ValueError("a goal yaw needs a lattice that turns (PlannerParams.max_turn >= 1)")
        goal_yaw = float(wrap(validation.finite("goal yaw", goal_yaw)))
    start = np.array([validation.finite("start x", start[0]), validation.finite("start y", start[1])])
    goal_xy = np.array([validation.finite("goal x", goal[0]), validation.finite("goal y", goal[1])])
    feet0 = np.array([start + [0.0, stance_width / 2], start - [0.0, stance_width / 2]])
    if _overlaps(feet0, prm, obstacles).any():
        raise ValueError("the start stance overlaps an obstacle")
    for ob in obstacles:
        if ob.xmin <= goal_xy[0] <= ob.xmax and ob.ymin <= goal_xy[1] <= ob.ymax:
            raise ValueError(f"the goal ({goal_xy[0]:g}, {goal_xy[1]:g}) is inside an obstacle {ob}")
    lattice = prm.landings()
    stride = 0.5 * float(np.hypot(np.abs(lattice[:, 0]).max(), lattice[:, 1].max()))  # midpoint travel per step
    quantum = min(prm.forward[2], prm.lateral[2]) / 2

    field = goal_distance(goal_xy, feet0, obstacles, prm.grid, grow=max(abs(v) for v in (*prm.sole_x, *prm.sole_y)))

    scale = prm.weight / stride
    if not np.isfinite(field(feet0.mean(axis=0)[None])[0]):
        empty = np.zeros((0, dim))
        return Plan(feet=feet0[None], swing=np.zeros(0, dtype=int), steps=empty, f_hat=np.zeros(0), reached=False,
                    reason="the goal is walled in: no way around the obstacles from the start", expansions=0,
                    checks=0, seconds=0.0, goal=(float(goal_xy[0]), float(goal_xy[1])), obstacles=obstacles,
                    yaw=np.zeros((1, 2)) if dim == 6 else None, goal_yaw=goal_yaw)
    threshold = acceptance_threshold(model, prm.conservative)
    if dim == 6:
        return _plan_turning(model, feet0, goal_xy, goal_yaw, obstacles, prm, field, scale, quantum, threshold)
    grown = _grown(obstacles, prm)
    args = [feet0, goal_xy, np.ascontiguousarray(lattice), float(quantum), np.ascontiguousarray(grown, dtype=float),
            field.origin, float(field.cell), np.ascontiguousarray(field.distance), float(scale),
            float(prm.goal_tolerance), 0, threshold, *model.kernel]
    model.warm()
    search(*args)  # no expansion: the compiled search loaded before the clock starts
    args[10] = int(prm.max_expansions)
    t0 = time.perf_counter()
    found, expansions, checks, _, feet, swing_of, parent, cost, steps, values = search(*args)
    seconds = time.perf_counter() - t0
    reason, chain = _chain(found, expansions, prm, feet, goal_xy, parent)
    moved = chain[1:]
    return Plan(feet=feet[chain], swing=1 - swing_of[moved].astype(int), steps=steps[moved].reshape(-1, 4),
                f_hat=values[moved], reached=found >= 0, reason=reason, expansions=int(expansions),
                checks=int(checks), seconds=seconds, goal=(float(goal_xy[0]), float(goal_xy[1])), obstacles=obstacles)


def _chain(found: int, expansions: int, prm: PlannerParams, feet: np.ndarray, goal_xy: np.ndarray,
           parent: np.ndarray) -> tuple[str, list[int]]:
    """(the reason there is no plan, '' when found; the states from a start to the goal, or to the state whose
    midpoint is closest to the goal) of a search's result."""
    if found < 0:
        reason = ("node budget exhausted" if expansions >= prm.max_expansions
                  else "no accepted transition leads on (the goal is out of the model's reach)")
        k = int(np.argmin(np.linalg.norm(feet.mean(axis=1) - goal_xy, axis=1)))  # the closest state
    else:
        reason, k = "", int(found)
    chain = []
    while k >= 0:
        chain.append(k)
        k = int(parent[k])
    chain.reverse()
    return reason, chain


def _plan_turning(model, feet0, goal_xy, goal_yaw, obstacles, prm, field, scale, quantum, threshold) -> Plan:
    """:func:`plan` with a turning-step model: the compiled search of :mod:`pipeline.planner.search_turning`."""
    from pipeline.planner.search_turning import search_turning

    raw = np.array([[ob.xmin, ob.xmax, ob.ymin, ob.ymax] for ob in obstacles], dtype=float).reshape(-1, 4).T
    sole = np.array([*prm.sole_x, *prm.sole_y], dtype=float)
    turn_rate = prm.max_turn * prm.yaw_step  # rad: the most a step turns the stance's heading
    turn_scale = float(prm.weight / turn_rate) if turn_rate > 0 else 0.0
    args = [feet0, goal_xy, np.nan if goal_yaw is None else float(goal_yaw), float(prm.yaw_tolerance),
            np.ascontiguousarray(prm.turning_landings()), float(quantum), float(prm.yaw_step),
            float(prm.turn_weight), turn_scale, float(prm.blend), np.ascontiguousarray(raw), sole, field.origin,
            float(field.cell), np.ascontiguousarray(field.distance), float(scale), float(prm.goal_tolerance), 0,
            threshold, *model.kernel]
    model.warm()
    search_turning(*args)  # no expansion: the compiled search loaded before the clock starts
    args[17] = int(prm.max_expansions)
    t0 = time.perf_counter()
    found, expansions, checks, _, cells, yaws, swing_of, parent, _, steps, values = search_turning(*args)
    seconds = time.perf_counter() - t0
    feet = feet0[None] + cells * quantum
    reason, chain = _chain(found, expansions, prm, feet, goal_xy, parent)
    moved = chain[1:]
    return Plan(feet=feet[chain], swing=1 - swing_of[moved].astype(int), steps=steps[moved].reshape(-1, 6),
                f_hat=values[moved], reached=found >= 0, reason=reason, expansions=int(expansions),
                checks=int(checks), seconds=seconds, goal=(float(goal_xy[0]), float(goal_xy[1])), obstacles=obstacles,
                yaw=wrap(yaws[chain] * prm.yaw_step), goal_yaw=goal_yaw)
