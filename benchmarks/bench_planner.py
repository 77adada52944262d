"""Time the model's two planning uses (#16): the footstep planner around two obstacles and the online correction.

    python benchmarks/bench_planner.py [--model PATH ...] [--repeats 9]

For every model (default: the newest shipped ``talos_step`` release, and the previous one as a baseline):

* **planner**: ``pipeline.planner.plan`` from standing to (3, 0.085) m around the README's two obstacles, the
  median and fastest of ``--repeats`` searches (the search's own clock, ``Plan.seconds``), and the transition checks
  per second, against the previous implementation (kept below: the same search in Python), interleaved, with a
  check that both find the same plan; then the model alone on a batch of 1 000 000 planner-like transitions
  (checks per second, batched);
* **correction**: the decisions of ``blink correct``'s scripted hand-guided walk (its requested steps), each timed
  with today's compiled :func:`pipeline.planner.correct.correct_step` and with the previous implementation (kept
  below: the same search in Python, one ``Evaluator.predict`` call per query), interleaved; the mean and max over
  the decisions (each decision: the median of its repeats) and their ratio, and the queries per decision; the
  largest difference between the two implementations' corrected landings (today's bisection stops at 1 cm, the
  previous one halved the segment 10 times: both then move 3 cm back, so they differ by less than 1 cm);
* **prepared correction**: the same decisions made from a prepared swing start (``prepare_start``, before the
  desired landing is known, as ``blink correct`` does), against the unprepared decision in the same loop, the
  preparation timed apart, and a check that both choose the same steps; once with warm caches, once with the
  caches emptied before each call (a 32 MB array written), as a controller's other work between a preparation
  and its decision would leave them.

``--baseline REV [--rounds 3]`` instead times the guided walks' decisions (4-D and turning releases, each alone in
its loop) and the 4-D plan with that git revision's pipeline (a temporary worktree, in a subprocess) and with
today's, alternately, and prints the medians side by side.

Then the turning-step release (``talos_step_yaw``, newest; ``--no-turning`` skips it): the planner on four scenes
with a goal yaw (around the two obstacles facing +y and facing 0.4 rad, open ground to (1, 1.5) facing +y, a half
turn in place), median of ``--repeats`` searches, against the 4-D model's plan of the two-obstacle scene timed in
the same loop; and the decisions of the turning guided walk (``guided_reference(turn=True)``), mean and max per
decision, against the 4-D walk's decisions timed in the same loop, then the same decisions prepared.
"""

from __future__ import annotations

import argparse
import heapq
import itertools
import json
import math
import time

import numpy as np

from pipeline.model.evaluator import Evaluator
from pipeline.model.registry import SHIPPED, release_folder
from pipeline.planner.astar import (
    LEFT,
    RIGHT,
    Obstacle,
    Plan,
    PlannerParams,
    _grown,
    _sole_overlaps,
    acceptance_threshold,
    goal_distance,
    plan,
)
from pipeline.planner.correct import (
    NOMINAL_LANDINGS,
    correct_step,
    guided_reference,
    guided_walk,
    prepare_start,
)

OBSTACLES = [Obstacle(0.8, -0.4, 1.2, 0.3), Obstacle(1.8, -0.1, 2.2, 0.6)]


def correct_step_python(model, step, nominal_landings=NOMINAL_LANDINGS, iterations=10, conservative=True,
                        backoff=0.03):
    """The correction before it was compiled (session 9), for the ratio: every query one ``predict`` call."""
    threshold = acceptance_threshold(model, conservative)
    value = model.predict(step)
    if value > threshold:
        return step, float(value), 1
    candidates = np.column_stack([np.broadcast_to(step[:2], nominal_landings.shape), nominal_landings])
    values = model.predict(candidates)
    ok = np.flatnonzero(values > threshold)
    pick = ok[np.argmin(np.linalg.norm(nominal_landings[ok] - step[2:], axis=1))]
    nominal, nominal_value = candidates[pick], float(values[pick])
    lo, hi, best, best_value = 0.0, 1.0, nominal, nominal_value
    for _ in range(iterations):
        t = 0.5 * (lo + hi)
        trial = nominal + t * (step - nominal)
        v = model.predict(trial)
        if v > threshold:
            lo, best, best_value = t, trial, float(v)
        else:
            hi = t
    length = float(np.linalg.norm(step[2:] - nominal[2:]))
    back = max(0.0, lo - backoff / length) if length > 0 else 0.0
    safer = nominal + back * (step - nominal)
    safer_value = model.predict(safer)
    if safer_value > threshold:
        best, best_value = safer, float(safer_value)
    return best, best_value, 2 + len(nominal_landings) + iterations


def plan_python(model, start: tuple[float, float] = (0.0, 0.085), goal: tuple[float, float] = (3.0, 0.085),
                obstacles: list[Obstacle] | None = None, params: PlannerParams | None = None,
                stance_width: float = 0.17) -> Plan:
    """The planner before its search was compiled (session 9), for the ratio: the same search in Python, one
    model batch per new swing-start offset."""
    prm = params or PlannerParams()  # the benchmark's input is valid: plan()'s checks are not repeated here
    obstacles = list(obstacles or [])
    goal_xy = np.array(goal, dtype=float)
    feet0 = np.array([np.add(start, [0.0, stance_width / 2]), np.subtract(start, [0.0, stance_width / 2])])
    lattice = prm.landings()
    stride = 0.5 * float(np.hypot(np.abs(lattice[:, 0]).max(), lattice[:, 1].max()))  # midpoint travel per step
    quantum = min(prm.forward[2], prm.lateral[2]) / 2

    def keys(feet: np.ndarray, swing: int) -> list[tuple]:
        """The lattice keys of states (k, 2, 2) whose next swing foot is ``swing``."""
        return [(*row, swing) for row in np.round(feet.reshape(-1, 4) / quantum).astype(int).tolist()]

    field = goal_distance(goal_xy, feet0, obstacles, prm.grid, grow=max(abs(v) for v in (*prm.sole_x, *prm.sole_y)))

    scale = prm.weight / stride

    def heuristic(feet: np.ndarray) -> np.ndarray:
        """(k,) for states (k, 2, 2)."""
        mid = 0.5 * (feet[:, 0] + feet[:, 1])
        around = field(mid)
        straight = np.hypot(mid[:, 0] - goal_xy[0], mid[:, 1] - goal_xy[1])  # the midpoint over a grown obstacle
        return scale * np.where(np.isfinite(around), around, straight)

    if not np.isfinite(field(feet0.mean(axis=0)[None])[0]):
        empty = np.zeros((0, 4))
        return Plan(feet=feet0[None], swing=np.zeros(0, dtype=int), steps=empty, f_hat=np.zeros(0), reached=False,
                    reason="the goal is walled in: no way around the obstacles from the start", expansions=0,
                    checks=0, seconds=0.0, goal=(float(goal_xy[0]), float(goal_xy[1])), obstacles=obstacles)
    model.predict(np.zeros((2, 4)) + model.lower)  # compiled kernels loaded before the clock starts
    threshold = acceptance_threshold(model, prm.conservative)
    t0 = time.perf_counter()
    counter = itertools.count()
    start_states = [(feet0, LEFT), (feet0, RIGHT)]
    frontier = []
    parent: dict[tuple, tuple | None] = {}
    data: dict[tuple, tuple] = {}
    cost: dict[tuple, float] = {}
    for feet, swing in start_states:
        k = keys(feet[None], swing)[0]
        h0 = float(heuristic(feet[None])[0])
        parent[k], data[k], cost[k] = None, (feet, swing, None, np.nan), 0.0
        heapq.heappush(frontier, (h0, h0, next(counter), 0.0, k))
    expansions = checks = 0
    table: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}  # swing-start offset -> (steps (k, 4), f_hat (k,))
    grown = _grown(obstacles, prm)
    found = None
    while frontier:
        _, _, _, g, k = heapq.heappop(frontier)
        if g > cost[k]:
            continue  # a stale entry: this state was reached more cheaply since
        feet, swing, _, _ = data[k]
        if math.hypot(0.5 * (feet[0, 0] + feet[1, 0]) - goal_xy[0], 0.5 * (feet[0, 1] + feet[1, 1]) - goal_xy[1]) \
                <= prm.goal_tolerance:
            found = k
            break
        if expansions >= prm.max_expansions:
            break
        expansions += 1
        support = feet[1 - swing]
        side = 1.0 if swing == LEFT else -1.0  # the model's y axis points from the support to the swing foot
        start_rel = (feet[swing] - support) * [1.0, side]
        world = support + lattice * [1.0, side]  # the lattice's landings (dx, |dy|) on the swing side
        free = ~_sole_overlaps(world, grown)
        if not free.any():
            continue
        # The transitions from this swing start, in the model's frame: the same for every state whose swing foot
        # sits at this offset from its support (a previous landing of the lattice, mirrored), so they are asked
        # to the model once per offset (about 90 of them) and not once per expansion.
        start_key = tuple(np.round(start_rel / quantum).astype(int).tolist())
        if start_key not in table:
            x_all = np.column_stack([np.broadcast_to(start_rel, lattice.shape), lattice])
            table[start_key] = (x_all, np.asarray(model.predict(x_all), dtype=np.float64))
            checks += len(lattice)
        x_all, values_all = table[start_key]
        x, values = x_all[free], values_all[free]
        ok = values > threshold
        landings, steps, accepted = world[free][ok], x[ok], values[ok]
        if not len(landings):
            continue
        new_feet = np.repeat(feet[None], len(landings), axis=0)
        new_feet[:, swing] = landings
        moved = landings - feet[swing]
        costs = (cost[k] + 1.0 + 0.5 * np.hypot(moved[:, 0], moved[:, 1])).tolist()
        hs = heuristic(new_feet).tolist()
        for j, nk in enumerate(keys(new_feet, 1 - swing)):
            c = costs[j]
            if c < cost.get(nk, np.inf):
                cost[nk], parent[nk], data[nk] = c, k, (new_feet[j], 1 - swing, steps[j], float(accepted[j]))
                heapq.heappush(frontier, (c + hs[j], hs[j], next(counter), c, nk))  # ties: nearer the goal first
    seconds = time.perf_counter() - t0
    if found is None:
        reason = ("node budget exhausted" if expansions >= prm.max_expansions
                  else "no accepted transition leads on (the goal is out of the model's reach)")
        k = min(cost, key=lambda n: np.linalg.norm(data[n][0].mean(axis=0) - goal_xy))  # the closest state
    else:
        reason, k = "", found
    chain = []
    while k is not None:
        chain.append(k)
        k = parent[k]
    chain.reverse()
    feet = np.array([data[n][0] for n in chain])
    moved = chain[1:]
    return Plan(feet=feet, swing=np.array([1 - data[n][1] for n in moved], dtype=int),
                steps=np.array([data[n][2] for n in moved]).reshape(-1, 4),
                f_hat=np.array([data[n][3] for n in moved]), reached=found is not None, reason=reason,
                expansions=expansions, checks=checks, seconds=seconds, goal=(float(goal_xy[0]), float(goal_xy[1])),
                obstacles=obstacles)


def planner_transitions(n: int, seed: int = 5) -> np.ndarray:
    """n transitions of the kind the planner asks: swing start beside the support sole, landing within reach."""
    rng = np.random.default_rng(seed)
    start = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(0.1, 0.45, n)])
    landing = np.column_stack([rng.uniform(-0.2, 0.4, n), rng.uniform(0.15, 0.45, n)])
    return np.column_stack([start, landing])


def time_planner(model: Evaluator, repeats: int) -> dict:
    seconds, previous, result = [], [], None
    reference = plan_python(model, goal=(3.0, 0.085), obstacles=OBSTACLES)
    for _ in range(repeats):  # interleaved: the search's own clock (Plan.seconds), both implementations
        result = plan(model, goal=(3.0, 0.085), obstacles=OBSTACLES)
        seconds.append(result.seconds)
        previous.append(plan_python(model, goal=(3.0, 0.085), obstacles=OBSTACLES).seconds)
    # the same plan: the same soles and f_hat to the bit; a step's swing start is the state's own offset, where
    # the Python search kept the first state's of the same lattice offset (equal to within rounding)
    same = (np.array_equal(result.feet, reference.feet) and np.allclose(result.steps, reference.steps, rtol=0,
                                                                          atol=1e-12)
            and np.array_equal(result.f_hat, reference.f_hat) and result.expansions == reference.expansions)
    batch = planner_transitions(1_000_000)
    model.predict(batch[:1000])
    t0 = time.perf_counter()
    model.feasible(batch, conservative=True)
    batched = batch.shape[0] / (time.perf_counter() - t0)
    return {"median_ms": 1e3 * float(np.median(seconds)), "min_ms": 1e3 * min(seconds), "steps": len(result.swing),
            "previous_median_ms": 1e3 * float(np.median(previous)), "same_plan": same,
            "expansions": result.expansions, "checks": result.checks,
            "checks_per_s": result.checks / float(np.median(seconds)), "batched_checks_per_s": batched}


def time_correction(model: Evaluator, requested: np.ndarray, repeats: int) -> dict:
    """Each decision timed ``repeats`` times with both implementations, interleaved; per decision the median of
    its repeats (a decision's cost, not the machine's hiccups), then the mean and max over the decisions."""
    new, old = np.zeros((repeats, len(requested))), np.zeros((repeats, len(requested)))
    difference, queries = 0.0, []
    for step_index, step in enumerate(requested):
        ours, _, asked = correct_step(model, step)
        reference = correct_step_python(model, step)[0]  # warm, and compare
        difference = max(difference, float(np.max(np.abs(ours - reference))))
        queries.append(asked)
        for r in range(repeats):
            t0 = time.perf_counter()
            correct_step(model, step)
            t1 = time.perf_counter()
            correct_step_python(model, step)
            t2 = time.perf_counter()
            new[r, step_index], old[r, step_index] = t1 - t0, t2 - t1
    new, old = np.median(new, axis=0), np.median(old, axis=0)
    return {"mean_us": 1e6 * new.mean(), "max_us": 1e6 * new.max(), "previous_mean_us": 1e6 * old.mean(),
            "previous_max_us": 1e6 * old.max(), "ratio": old.mean() / new.mean(), "max_step_difference": difference,
            "queries_mean": float(np.mean(queries)), "queries_max": int(np.max(queries))}


_EVICTION = np.zeros(4 << 20)  # 32 MB: more than this machine's caches hold


def evict() -> None:
    """Push the model's tables out of the caches, as a controller's other work (the LMPC, the state estimate)
    between a preparation and its decision, 0.88 s later, would."""
    np.add(_EVICTION, 1.0, out=_EVICTION)


def time_prepared(model: Evaluator, requested: np.ndarray, repeats: int, cold: bool = False) -> dict:
    """Each decision as a controller that prepares the swing start makes it: interleaved, ``repeats`` times, the
    unprepared decision (:func:`correct_step` alone), the preparation (:func:`prepare_start`, before the desired
    landing is known) and the prepared decision; with ``cold``, the caches emptied (:func:`evict`) before each of
    the three. Per decision the median of its repeats, then the mean and max over the decisions, us, and the
    slowest single repeat; and a check that both decisions choose the same step to the bit."""
    h = model.dim // 2
    times = np.zeros((3, repeats, len(requested)))
    same, queries = True, []
    for i, step in enumerate(requested):
        prepared = prepare_start(model, step[:h])
        plain, ready = correct_step(model, step), correct_step(model, step, prepared=prepared)
        same &= bool(np.array_equal(plain[0], ready[0]) and plain[1] == ready[1])
        queries.append((plain[2], ready[2]))
        for r in range(repeats):
            for j in range(3):
                if cold:
                    evict()
                t0 = time.perf_counter()
                if j == 0:
                    correct_step(model, step)
                elif j == 1:
                    prepared = prepare_start(model, step[:h])
                else:
                    correct_step(model, step, prepared=prepared)
                times[j, r, i] = time.perf_counter() - t0
    plain_us, prepare_us, ready_us = 1e6 * np.median(times, axis=1)
    queries = np.array(queries)
    return {"plain_mean_us": plain_us.mean(), "plain_max_us": plain_us.max(), "mean_us": ready_us.mean(),
            "max_us": ready_us.max(), "prepare_mean_us": prepare_us.mean(), "prepare_max_us": prepare_us.max(),
            "slowest_us": 1e6 * times[2].max(), "plain_slowest_us": 1e6 * times[0].max(), "same": same,
            "plain_queries_max": int(queries[:, 0].max()), "queries_max": int(queries[:, 1].max()),
            "decisions": len(requested), "cold": cold,
            "accepted_at_once_us": float(ready_us[queries[:, 1] == 1].mean()) if np.any(queries[:, 1] == 1) else np.nan}


def print_prepared(c: dict) -> None:
    caches = "caches emptied before each call" if c["cold"] else "warm caches"
    print(f"  prepared correction, {caches} ({c['decisions']} decisions, at most {c['queries_max']} queries against "
          f"{c['plain_queries_max']}): {c['mean_us']:.1f} us mean, {c['max_us']:.1f} us max (slowest repeat "
          f"{c['slowest_us']:.1f}), against {c['plain_mean_us']:.1f} / {c['plain_max_us']:.1f} us (slowest "
          f"{c['plain_slowest_us']:.1f}) unprepared in the same loop ({c['plain_max_us'] / c['max_us']:.2f}x at the "
          f"max); the decisions on a step accepted at once (one query) {c['accepted_at_once_us']:.1f} us on average; "
          f"each swing start prepared in {c['prepare_mean_us']:.0f} us mean, {c['prepare_max_us']:.0f} us max, "
          f"before its desired landing; {'the same steps' if c['same'] else 'DIFFERENT STEPS'}")


TURNING_SCENES = (("two obstacles, facing +y", (3.0, 0.085), OBSTACLES, math.pi / 2),
                  ("two obstacles, facing 0.4 rad", (3.0, 0.085), OBSTACLES, 0.4),
                  ("open ground to (1, 1.5), facing +y", (1.0, 1.5), [], math.pi / 2),
                  ("half turn in place", (0.0, 0.085), [], math.pi))


def time_turning(turning: Evaluator, flat: Evaluator, repeats: int) -> None:
    """Print the turning planner's scenes and the turning guided walk's decisions, each against the 4-D model's
    counterpart timed in the same loop."""
    for name, goal, obstacles, goal_yaw in TURNING_SCENES:
        ours, base, result = [], [], None
        for _ in range(repeats):
            result = plan(turning, goal=goal, obstacles=obstacles, goal_yaw=goal_yaw)
            ours.append(result.seconds)
            base.append(plan(flat, goal=(3.0, 0.085), obstacles=OBSTACLES).seconds)
        ms, base_ms = 1e3 * float(np.median(ours)), 1e3 * float(np.median(base))
        print(f"  turning planner, {name}: {ms:.1f} ms median ({len(result.swing)} steps, {result.expansions} "
              f"expansions, {result.checks} transition checks, {'reached' if result.reached else 'NOT reached'}); "
              f"the 4-D plan around two obstacles {base_ms:.1f} ms in the same loop: {ms / base_ms:.2f}x")
    decisions = guided_walk(turning, guided_reference(turn=True)[1]).requested
    flat_decisions = guided_walk(flat, guided_reference()[1]).requested
    times = {"turning": np.zeros((repeats, len(decisions))), "4-D": np.zeros((repeats, len(flat_decisions)))}
    for r in range(repeats):
        for label, model, steps in (("turning", turning, decisions), ("4-D", flat, flat_decisions)):
            for i, step in enumerate(steps):
                t0 = time.perf_counter()
                correct_step(model, step)
                times[label][r, i] = time.perf_counter() - t0
    t, f = 1e6 * np.median(times["turning"], axis=0), 1e6 * np.median(times["4-D"], axis=0)
    print(f"  turning correction ({len(decisions)} decisions): {t.mean():.1f} us mean, {t.max():.1f} us max; the 4-D "
          f"walk's {len(flat_decisions)} decisions in the same loop {f.mean():.1f} / {f.max():.1f} us: "
          f"{t.mean() / f.mean():.2f}x")
    for cold in (False, True):
        print_prepared(time_prepared(turning, decisions, repeats, cold))


def walk_decisions(repeats: int) -> dict[str, float]:
    """The guided walks' decisions of the newest 4-D and turning releases, alone in their loop (no other
    implementation in between): per decision the median of ``repeats``; the mean and max over the decisions, us,
    and the 4-D plan around the two obstacles, median ms; and the mean over the decisions whose step the model
    accepts at once (one query: mostly the cost of the call)."""
    out = {}
    for name, turn in (("talos_step", False), ("talos_step_yaw", True)):
        model = Evaluator.load(release_folder(name) / f"{name}.npz")
        steps = guided_walk(model, guided_reference(turn=turn)[1]).requested
        accepted = np.array([correct_step(model, step)[2] == 1 for step in steps])
        times = np.zeros((repeats, len(steps)))
        for r in range(repeats):
            for i, step in enumerate(steps):
                t0 = time.perf_counter()
                correct_step(model, step)
                times[r, i] = time.perf_counter() - t0
        per_decision = 1e6 * np.median(times, axis=0)
        out[f"{name} mean"], out[f"{name} max"] = float(per_decision.mean()), float(per_decision.max())
        out[f"{name} accepted at once, mean"] = float(per_decision[accepted].mean())  # the call's own cost
        if not turn:
            out["plan ms"] = 1e3 * float(np.median([plan(model, goal=(3.0, 0.085), obstacles=OBSTACLES).seconds
                                                    for _ in range(repeats)]))
    return out


def against_revision(revision: str, rounds: int, repeats: int) -> None:
    """:func:`walk_decisions` with ``revision``'s pipeline (a worktree, in a subprocess) and with today's,
    alternately, ``rounds`` times; medians side by side."""
    from revision import alternate, python_in, worktree  # here: the module imports as benchmarks.* too

    runs: dict[str, list[dict[str, float]]] = {"previous": [], "current": []}
    with worktree(revision) as tree:
        for r, who in alternate(rounds):
            if who == "current":
                runs[who].append(walk_decisions(repeats))
            else:
                out = python_in(tree, __file__, "--serve", "--repeats", str(repeats))
                runs[who].append(json.loads(out.strip().splitlines()[-1]))
            if len(runs["previous"]) == len(runs["current"]):
                print(f"round {r + 1} of {rounds} done", flush=True)
    print(f"median of {rounds} rounds; previous = {revision}; per decision the median of {repeats} repeats")
    for key in [k for k in runs["current"][0] if k in runs["previous"][0]]:  # an older script may lack some
        old = float(np.median([run[key] for run in runs["previous"]]))
        new = float(np.median([run[key] for run in runs["current"]]))
        unit = "ms" if key.endswith("ms") else "us"
        label = key.replace(" ms", "") if unit == "ms" else f"{key} per decision"
        print(f"  {label:52s} {old:7.1f} -> {new:7.1f} {unit} ({old / new:4.2f}x)", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", help="evaluator file(s) (default: the two newest releases)")
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--no-turning", action="store_true", help="skip the turning-step release")
    parser.add_argument("--baseline", default=None, help="git revision: its guided-walk decisions and 4-D plan "
                        "timed beside today's, alternately")
    parser.add_argument("--rounds", type=int, default=3, help="alternate rounds with --baseline")
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)  # the --baseline subprocess
    args = parser.parse_args()
    if args.serve:
        print(json.dumps(walk_decisions(args.repeats)))
        return
    if args.baseline:
        if args.rounds < 1:
            parser.error("--rounds must be at least 1")
        against_revision(args.baseline, args.rounds, args.repeats)
        return
    paths = args.model
    if not paths:
        newest = release_folder("talos_step")
        versions = sorted((p for p in newest.parent.iterdir() if p.is_dir()), key=lambda p: p.name)
        paths = [str(v / "talos_step.npz") for v in versions[-2:]][::-1]
    print(f"shipped releases under {SHIPPED}")
    _, velocity = guided_reference()
    for path in paths:
        model = Evaluator.load(path)
        requested = guided_walk(model, velocity).requested  # the walk's own decisions with this model
        p = time_planner(model, args.repeats)
        c = time_correction(model, requested, args.repeats)
        print(f"{path}")
        print(f"  planner around two obstacles: {p['median_ms']:.1f} ms median, {p['min_ms']:.1f} ms fastest "
              f"({p['steps']} steps, {p['expansions']} expansions, {p['checks']} transition checks, "
              f"{p['checks_per_s'] / 1e6:.2f} M/s in the search); previous implementation "
              f"{p['previous_median_ms']:.1f} ms: {p['previous_median_ms'] / p['median_ms']:.1f}x, "
              f"{'the same plan' if p['same_plan'] else 'A DIFFERENT PLAN'}; batched checks "
              f"{p['batched_checks_per_s'] / 1e6:.2f} M/s")
        print(f"  correction ({len(requested)} decisions, {c['queries_mean']:.1f} queries each on average, at most "
              f"{c['queries_max']}; per decision the median of {args.repeats} repeats): "
              f"{c['mean_us']:.1f} us mean, {c['max_us']:.1f} us max; "
              f"previous implementation {c['previous_mean_us']:.1f} / {c['previous_max_us']:.1f} us: "
              f"{c['ratio']:.2f}x; largest difference of the corrected steps {c['max_step_difference']:.1e} m")
        for cold in (False, True):
            print_prepared(time_prepared(model, requested, args.repeats, cold))

    if not args.no_turning:
        yaw = release_folder("talos_step_yaw")
        print(f"{yaw / 'talos_step_yaw.npz'}")
        time_turning(Evaluator.load(yaw / "talos_step_yaw.npz"), Evaluator.load(paths[0]), args.repeats)


if __name__ == "__main__":
    main()
