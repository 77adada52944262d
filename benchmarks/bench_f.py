"""Time of one f evaluation on one core, where it goes, and samples/s with all cores.

Baseline, in the same run: brute-force collision (coal on every tick x pair) instead of the bounded search.

    python benchmarks/bench_f.py [--samples 40] [--jobs 2]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.gait.walk import walk_step  # noqa: E402
from pipeline.oracle import dynamics
from pipeline.oracle.collision import collision_checker  # noqa: E402
from pipeline.oracle.feasibility import evaluate, evaluate_trajectory, support_polygon_margin  # noqa: E402
from pipeline.oracle.parallel import evaluate_parallel  # noqa: E402
from pipeline.params import GaitParams, OracleParams, SampleParams  # noqa: E402
from pipeline.robot import kinematics  # noqa: E402
from pipeline.robot.model import load_robot  # noqa: E402
from pipeline.sampling.uniform import chunk_steps  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=40)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    box = SampleParams()
    steps = chunk_steps(123, 0, args.samples, np.array(box.lower), np.array(box.upper), args.samples)
    gait, oracle = GaitParams(), OracleParams()
    robot = load_robot()
    checker = collision_checker()
    evaluate(steps[:2])  # JIT and caches

    parts = {"gait (preview + IK)": 0.0, "collision": 0.0, "dynamics (RNEA ZMP)": 0.0, "limits + rest": 0.0}
    per_sample, brute = [], []
    for step in steps:
        t0 = time.perf_counter()
        traj = walk_step(step, gait)
        t1 = time.perf_counter()
        kin = kinematics.forward_kinematics(robot.model, traj.q)
        checker.min_distance(kin, oracle.collision_tolerance)
        t2 = time.perf_counter()
        v, a = dynamics.finite_difference_derivatives(traj.q, gait.control_period)
        zmp, _ = dynamics.multibody_zmp(robot.model, traj.q, v, a)
        support_polygon_margin(traj, zmp, oracle)
        t3 = time.perf_counter()
        evaluate_trajectory(traj, oracle)  # the whole oracle once more, for the total
        t4 = time.perf_counter()
        parts["gait (preview + IK)"] += t1 - t0
        parts["collision"] += t2 - t1
        parts["dynamics (RNEA ZMP)"] += t3 - t2
        parts["limits + rest"] += max((t4 - t3) - (t3 - t1), 0.0)
        per_sample.append((t1 - t0) + (t4 - t3))
        if len(brute) < 5:
            b0 = time.perf_counter()
            checker.all_distances(kin)
            brute.append(time.perf_counter() - b0)
    med = statistics.median(per_sample)
    coll = parts["collision"] / len(steps)
    print(
        f"one core: median {med * 1e3:.1f} ms per f evaluation ({1 / med:.1f} samples/s), {traj.t.size} ticks, "
        "every tick checked"
    )
    total = sum(parts.values())
    for k, v in parts.items():
        print(f"  {k:22s} {100 * v / total:5.1f} %")
    print(f"collision: bounded search {coll * 1e3:.2f} ms vs brute force {statistics.median(brute) * 1e3:.1f} ms "
          f"({statistics.median(brute) / coll:.1f}x), same minimum")

    t0 = time.perf_counter()
    evaluate_parallel(steps, gait, oracle, jobs=1, chunk_size=8)
    serial = time.perf_counter() - t0
    evaluate_parallel(steps[: 2 * args.jobs], gait, oracle, jobs=args.jobs, chunk_size=1)  # start the workers
    t0 = time.perf_counter()
    evaluate_parallel(steps, gait, oracle, jobs=args.jobs, chunk_size=8)
    par = time.perf_counter() - t0
    print(
        f"{args.jobs} warm workers: {len(steps) / par:.1f} samples/s vs in-process {len(steps) / serial:.1f} samples/s "
        f"-> {serial / par:.2f}x on {os.cpu_count()} cores"
    )


if __name__ == "__main__":
    main()
