"""Time of one full step trajectory (all ticks, IK included) on one core, and where it goes.

Baseline, measured in the same run on the same trajectories: the textbook route, a damped Gauss-Newton
whole-body IK on Pinocchio Jacobians, tick by tick, warm-started (pipeline.robot.ik_numeric), fed with the same plan.

    python benchmarks/bench_gait.py [--repeats 30]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.gait.walk import walk_step  # noqa: E402
from pipeline.robot import ik_numeric  # noqa: E402
from pipeline.robot.model import load_robot  # noqa: E402

STEPS = {
    "in place": [0.0, 0.17, 0.0, 0.17],
    "forward 20 cm": [0.0, 0.17, 0.2, 0.17],
    "diagonal": [-0.1, 0.2, 0.15, 0.3],
    "unreachable 1 m": [0.0, 0.17, 1.0, 0.17],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--baseline-repeats", type=int, default=3)
    args = ap.parse_args()
    robot = load_robot()
    walk_step(STEPS["forward 20 cm"])  # JIT compilation and caches, not timed
    print(f"{'step':18s} {'ticks':>6s} {'blink ms':>9s} {'baseline ms':>12s} {'speed-up':>9s}  max |q - q_baseline|")
    parts_total: dict[str, float] = {}
    all_times = []
    for name, step in STEPS.items():
        times = []
        for _ in range(args.repeats):
            timings: dict[str, float] = {}
            t0 = time.perf_counter()
            traj = walk_step(step, timings=timings)
            times.append(time.perf_counter() - t0)
            for k, v in timings.items():
                parts_total[k] = parts_total.get(k, 0.0) + v
        all_times += times
        base_times = []
        for _ in range(args.baseline_repeats):
            t0 = time.perf_counter()
            q_ref, _, _ = ik_numeric.solve_trajectory(robot, robot.reference_configuration(), traj.left_sole_planned,
                                                      traj.right_sole_planned, traj.com_planned)
            base_times.append(time.perf_counter() - t0)
        med, base_med = statistics.median(times), statistics.median(base_times)
        diff = np.abs(q_ref - traj.q).max() if traj.ik_converged else float("nan")
        print(f"{name:18s} {traj.t.size:6d} {med * 1e3:9.2f} {base_med * 1e3:12.1f} {base_med / med:8.1f}x  {diff:.1e}")
    total = sum(parts_total.values())
    print(f"\nmedian over all steps: {statistics.median(all_times) * 1e3:.2f} ms per step transition (target < 30 ms)")
    print("share of walk_step time per part:")
    for k, v in sorted(parts_total.items(), key=lambda kv: -kv[1]):
        print(f"  {k:16s} {100 * v / total:5.1f} %")
    print("(baseline diff on the unreachable step is n/a: the two IKs fail differently)")


if __name__ == "__main__":
    main()
