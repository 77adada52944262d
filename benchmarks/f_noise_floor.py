"""The noise floor of f at the frontier: does its sign change more than once along a short line through f = 0?

Frontier points are found by bisection (to 1e-4 m) between feasible and infeasible uniform steps of the box; through
each, f is evaluated at ``--points`` steps spaced evenly over +-``--half-length`` along a random direction. A smooth
f changes sign once along such a line (or not at all, if the line is tangent); more changes are noise at that
scale, and the limiting terms on both sides of each change say which constraint makes it. Also printed: the median
|df| per mm along the lines.

    python benchmarks/f_noise_floor.py [--frontier 100] [--points 41] [--half-length 0.001] [--seed 5]
"""

from __future__ import annotations

import argparse
import collections

import numpy as np

from pipeline.oracle.feasibility import evaluate
from pipeline.params import TERM_NAMES, SampleParams
from pipeline.sampling.uniform import chunk_steps, robot_box


def bisect(a: np.ndarray, b: np.ndarray, tolerance: float = 1e-4) -> np.ndarray:
    """Points within ``tolerance`` m of a sign change on the segments a (feasible) - b (infeasible)."""
    while np.max(np.linalg.norm(a - b, axis=1)) > tolerance:
        mid = 0.5 * (a + b)
        ok = evaluate(mid).f > 0
        a, b = np.where(ok[:, None], mid, a), np.where(ok[:, None], b, mid)
    return 0.5 * (a + b)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frontier", type=int, default=100)
    ap.add_argument("--points", type=int, default=41)
    ap.add_argument("--half-length", type=float, default=0.001, help="m")
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args()
    box = robot_box(SampleParams())  # Talos's step box
    rng = np.random.default_rng(args.seed)
    uniform = chunk_steps(args.seed, 0, 4000, np.array(box.lower), np.array(box.upper), 4000)
    f = evaluate(uniform).f
    good, bad = uniform[f > 0], uniform[f <= 0]
    centres = bisect(good[rng.integers(0, len(good), args.frontier)], bad[rng.integers(0, len(bad), args.frontier)])
    offsets = np.linspace(-args.half_length, args.half_length, args.points)
    changes = np.zeros(args.frontier, dtype=int)
    causes: collections.Counter = collections.Counter()
    slopes = []
    for i, c in enumerate(centres):
        u = rng.normal(size=4)
        u /= np.linalg.norm(u)
        line = evaluate(c + offsets[:, None] * u)
        sign = line.f > 0
        flips = np.flatnonzero(sign[1:] != sign[:-1])
        changes[i] = flips.size
        slopes.append(np.median(np.abs(np.diff(line.f))) / (offsets[1] - offsets[0]) * 1e-3)
        if flips.size > 1:
            for k in flips:
                causes[(TERM_NAMES[line.limiting[k]], TERM_NAMES[line.limiting[k + 1]])] += 1
    spacing = (offsets[1] - offsets[0]) * 1e3
    print(f"{args.frontier} frontier points, lines of {args.points} steps over +-{args.half_length * 1e3:g} mm "
          f"({spacing:.3f} mm apart)")
    for k, v in sorted(collections.Counter(changes.tolist()).items()):
        print(f"  {v:4d} lines with {k} sign change(s)")
    print(f"  median |df| per mm along the lines: {np.median(slopes):.4f}")
    if causes:
        print("  limiting terms on both sides of the changes on lines with more than one:")
        for (a, b), v in causes.most_common():
            print(f"    {a} -> {b}: {v}")


if __name__ == "__main__":
    main()
