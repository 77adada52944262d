"""Cost of one f evaluation on one core against the previous implementation, on the same steps, in one run.

The previous implementation is a git revision of this repository (default: the last commit before the compiled
oracle), checked out in a temporary worktree and run in a subprocess that evaluates the same steps, chunk by chunk,
interleaved with the current code so that both see the same machine load. Printed: median time per f for both and
the ratio, where the current time goes, and how far the two f are apart (max |difference|, sign flips) on uniform
steps of the box and on steps near f = 0 (found by bisection between feasible and infeasible uniform steps).

``--robot g1`` compares on that robot's box, each revision with its own preset's settings (the baseline must
know the robot: 5190025 or later); ``--reference`` adds a third f, the current code with the CoM correction
converged to 1e-11 m (60 iterations), and prints how far each implementation is from it.

``--robots talos,romeo,g1`` instead times f per robot (#14), each on uniform steps of its own box with its preset's
settings, interleaved chunk by chunk in one process, and prints each robot's median against Talos's.

    python benchmarks/bench_f.py [--uniform 1000] [--frontier 300] [--baseline REV] [--jobs 2]
    python benchmarks/bench_f.py --robot g1 --baseline 5190025 --uniform 300 --frontier 150 --reference
    python benchmarks/bench_f.py --robots talos,romeo,g1 [--uniform 300]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline import params as params_mod  # noqa: E402
from pipeline.oracle.feasibility import evaluate, robot_oracle  # noqa: E402
from pipeline.oracle.parallel import evaluate_parallel  # noqa: E402
from pipeline.sampling.uniform import chunk_steps, robot_box  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
BASELINE = "682ee10"  # the layout commit: the oracle of the 2010-rule model, before it was compiled
CHUNK = 20

# Runs inside the baseline worktree: reads a .npy path per line, answers with f and seconds per step as JSON.
# argv: robot, preset path or "" (Talos's defaults: the baseline's evaluate() as it was called then).
SERVER = """
import json, sys, time
import numpy as np
from pipeline.oracle.feasibility import evaluate
robot, preset = sys.argv[1], sys.argv[2] or None
if preset is None:
    def walk(s):
        return evaluate(s)
else:
    from pipeline import params
    gait, oracle = params.gait_params(preset), params.oracle_params(preset)
    def walk(s):
        return evaluate(s, gait, oracle, robot)
walk(np.load(sys.argv[3])[:1])
print("ready", flush=True)
for line in sys.stdin:
    steps = np.load(line.strip())
    f, t = [], []
    for s in steps:
        t0 = time.perf_counter()
        f.append(float(walk(s[None]).f[0]))
        t.append(time.perf_counter() - t0)
    print(json.dumps({"f": f, "t": t}), flush=True)
"""


def frontier_steps(uniform: np.ndarray, f: np.ndarray, count: int, iterations: int = 7, walk=None) -> np.ndarray:
    """Steps near f = 0: bisection (with the current f, ``walk``: steps -> FeasibilityBatch) between feasible and
    infeasible uniform steps."""
    walk = walk or evaluate
    rng = np.random.default_rng(7)
    good, bad = uniform[f > 0], uniform[f <= 0]
    a = good[rng.integers(0, len(good), count)]
    b = bad[rng.integers(0, len(bad), count)]
    for _ in range(iterations):
        mid = 0.5 * (a + b)
        feasible = walk(mid).f > 0
        a = np.where(feasible[:, None], mid, a)
        b = np.where(feasible[:, None], b, mid)
    return 0.5 * (a + b)


PRESETS = {"talos": None, "romeo": REPO / "presets/romeo.yaml", "g1": REPO / "presets/g1.yaml"}


def per_robot(robots: list[str], count: int) -> None:
    """Median f per robot on ``count`` uniform steps of its box, interleaved, against Talos's (the first)."""
    setups = {}
    for name in robots:
        preset = PRESETS.get(name)
        gait = params_mod.gait_params(preset)
        oracle = robot_oracle(params_mod.oracle_params(preset), name)
        box = robot_box(params_mod.sample_params(preset), name)
        steps = chunk_steps(123, 0, count, np.array(box.lower), np.array(box.upper), count)
        evaluate(steps[:2], gait, oracle, name)  # JIT and caches
        setups[name] = (gait, oracle, steps)
    times: dict[str, list[float]] = {name: [] for name in robots}
    parts: dict[str, dict[str, float]] = {name: {} for name in robots}
    for start in range(0, count, CHUNK):
        for name, (gait, oracle, steps) in setups.items():
            for s in steps[start:start + CHUNK]:
                t0 = time.perf_counter()
                evaluate(s[None], gait, oracle, name, timings=parts[name])
                times[name].append(time.perf_counter() - t0)
    reference = statistics.median(times[robots[0]])
    print(f"f per robot, {count} uniform steps of each robot's box, one core, interleaved chunks of {CHUNK}")
    for name in robots:
        med = statistics.median(times[name])
        top = sorted(parts[name].items(), key=lambda kv: -kv[1])[:3]
        where = ", ".join(f"{k} {v / count * 1e3:.2f} ms" for k, v in top)
        print(f"  {name:6s} median {med * 1e3:6.2f} ms per f  ({med / reference:.2f}x {robots[0]}; {where})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uniform", type=int, default=1000, help="uniform steps of the box")
    ap.add_argument("--frontier", type=int, default=300, help="steps near f = 0")
    ap.add_argument("--baseline", default=BASELINE, help="git revision of the previous implementation")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--robots", default=None, help="comma-separated robots to time against the first (no baseline)")
    ap.add_argument("--robot", default="talos", help="the robot of the baseline comparison (its preset's settings)")
    ap.add_argument("--reference", action="store_true", help="also compare both with a 1e-11 m CoM solve")
    args = ap.parse_args()
    if args.robots:
        per_robot(args.robots.split(","), args.uniform)
        return
    preset = PRESETS.get(args.robot, REPO / "presets" / f"{args.robot}.yaml")
    gait, oracle = params_mod.gait_params(preset), params_mod.oracle_params(preset)

    def walk(s, gait=gait):
        return evaluate(s, gait, oracle, args.robot)

    box = robot_box(params_mod.sample_params(preset), args.robot)  # the robot's step box (Talos's: the defaults)
    uniform = chunk_steps(123, 0, args.uniform, np.array(box.lower), np.array(box.upper), args.uniform)
    walk(uniform[:2])  # JIT and caches
    f_uniform = walk(uniform).f
    steps = np.vstack([uniform, frontier_steps(uniform, f_uniform, args.frontier, walk=walk)])
    kinds = np.array(["uniform"] * len(uniform) + ["frontier"] * (len(steps) - len(uniform)))

    from revision import worktree  # here: the tests import this module as benchmarks.bench_f

    with tempfile.TemporaryDirectory() as tmp, worktree(args.baseline) as tree:
        np.save(Path(tmp) / "first.npy", steps[:1])
        # the baseline reads its own revision's preset (the settings its models were built with)
        old_preset = tree / Path(preset).relative_to(REPO) if preset else ""
        server = subprocess.Popen([sys.executable, "-c", SERVER, args.robot, str(old_preset),
                                   str(Path(tmp) / "first.npy")], cwd=tree, stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(tree)})
        assert server.stdout.readline().strip() == "ready"
        f_new, t_new, f_old, t_old = [], [], [], []
        parts: dict[str, float] = {}
        for start in range(0, len(steps), CHUNK):
            chunk = steps[start:start + CHUNK]
            path = Path(tmp) / f"chunk{start}.npy"
            np.save(path, chunk)
            server.stdin.write(f"{path}\n")
            server.stdin.flush()
            answer = json.loads(server.stdout.readline())
            f_old += answer["f"]
            t_old += answer["t"]
            for s in chunk:
                t0 = time.perf_counter()
                f_new.append(float(evaluate(s[None], gait, oracle, args.robot, timings=parts).f[0]))
                t_new.append(time.perf_counter() - t0)
        server.stdin.close()
        server.wait()

    f_new, f_old = np.array(f_new), np.array(f_old)
    med_new, med_old = statistics.median(t_new), statistics.median(t_old)
    print(f"{len(steps)} steps ({args.uniform} uniform, {len(steps) - args.uniform} near f = 0), every 5 ms tick "
          f"checked, one core, interleaved chunks of {CHUNK}")
    print(f"  baseline {args.baseline}: median {med_old * 1e3:6.2f} ms per f, mean {np.mean(t_old) * 1e3:6.2f} ms")
    print(f"  current:          median {med_new * 1e3:6.2f} ms per f, mean {np.mean(t_new) * 1e3:6.2f} ms"
          f"  -> {med_old / med_new:.2f}x (median), {np.mean(t_old) / np.mean(t_new):.2f}x (mean)")
    total = sum(parts.values())
    print("  where the current time goes:")
    for name, seconds in sorted(parts.items(), key=lambda kv: -kv[1]):
        print(f"    {name:22s} {100 * seconds / total:5.1f} %  {seconds / len(steps) * 1e3:6.3f} ms")
    for kind in ("uniform", "frontier"):
        m = kinds == kind
        diff = np.abs(f_new[m] - f_old[m])
        flips = int(np.sum((f_new[m] > 0) != (f_old[m] > 0)))
        print(f"  same f, {kind:8s}: max |f - f_baseline| {diff.max():.2e}, median {np.median(diff):.1e}, "
              f"sign flips {flips} of {m.sum()}, median |f| {np.median(np.abs(f_old[m])):.2e}")
    if args.reference:
        tight = dataclasses.replace(gait, ik_tolerance=1e-11, ik_max_iterations=60)
        f_ref = walk(steps, tight).f
        for kind in ("uniform", "frontier"):
            m = kinds == kind
            for label, f in (("baseline", f_old), ("current", f_new)):
                diff = np.abs(f[m] - f_ref[m])
                flips = int(np.sum((f[m] > 0) != (f_ref[m] > 0)))
                print(f"  {label:8s} vs the 1e-11 m solve, {kind:8s}: max |df| {diff.max():.2e}, on its feasible "
                      f"steps {diff[f_ref[m] > 0].max(initial=0.0):.2e}, sign flips {flips}")

    some = uniform[: 40 * args.jobs]
    t0 = time.perf_counter()
    evaluate_parallel(some, gait, oracle, jobs=1, chunk_size=8, robot=args.robot)
    serial = time.perf_counter() - t0
    evaluate_parallel(some[: 2 * args.jobs], gait, oracle, jobs=args.jobs, chunk_size=1, robot=args.robot)  # warm
    t0 = time.perf_counter()
    evaluate_parallel(some, gait, oracle, jobs=args.jobs, chunk_size=8, robot=args.robot)
    par = time.perf_counter() - t0
    print(f"{args.jobs} warm workers: {len(some) / par:.1f} samples/s vs in-process {len(some) / serial:.1f} "
          f"samples/s -> {serial / par:.2f}x on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
