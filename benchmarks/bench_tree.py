"""Tree sampling against plain uniform sampling at the same budgets, on analytic functions with known frontiers.

Prints, side by side, the sign misclassification (nearest-sample rule, on 20 000 independent uniform test points)
and the share of samples within eps of the frontier, for uniform sampling and for the tree with a rho_boost
sweep; plus the tree's own cost.

    python benchmarks/bench_tree.py [--dims 2 4] [--budgets 1000 4000] [--rhos 0.2 0.5 0.8]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pipeline.sampling import analytic
from pipeline.sampling.tree import BoxTree, nearest_sample_sign, refine


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dims", type=int, nargs="+", default=[2, 4])
    ap.add_argument("--budgets", type=int, nargs="+", default=[1000, 4000])
    ap.add_argument("--rhos", type=float, nargs="+", default=[0.2, 0.5, 0.8])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fps-margin", type=float, default=0.0)
    args = ap.parse_args()
    header = f"{'function':15s} {'d':>2s} {'budget':>6s} | {'uniform err':>11s} {'band':>5s} | " + " | ".join(
        f"rho={r:<4g} err  band" for r in args.rhos)
    print(header)
    print("-" * len(header))
    ratios = []
    for d in args.dims:
        eps = 0.01 * d
        test = np.random.default_rng(12345).random((20000, d))
        for name, make in analytic.FUNCTIONS.items():
            f = make(d)
            value = f(test)
            truth = value > 0
            for budget in args.budgets:
                u = np.random.default_rng(args.seed + 1000).random((budget, d))
                uniform = BoxTree(np.zeros(d), np.ones(d))
                uniform.insert(u, f(u))
                err_u = np.mean(nearest_sample_sign(uniform, test) != truth)
                band_u = np.mean(np.abs(f(u)) < eps)
                cells = []
                for rho in args.rhos:
                    t0 = time.perf_counter()
                    tree = refine(f, np.zeros(d), np.ones(d), budget, rho_boost=rho, batch=16, seed=args.seed,
                                  fps_margin=args.fps_margin)
                    elapsed = time.perf_counter() - t0
                    err = np.mean(nearest_sample_sign(tree, test) != truth)
                    ratios.append((err_u / err if err > 0 else np.inf, budget / elapsed))
                    cells.append(f"{err:8.4f} {np.mean(np.abs(tree.y) < eps):5.3f}")
                print(f"{name:15s} {d:2d} {budget:6d} | {err_u:11.4f} {band_u:5.3f} | " + " | ".join(cells))
    errs = np.array([r for r, _ in ratios if np.isfinite(r)])
    print(f"\nerror ratio uniform/tree over all rows and rhos: median {np.median(errs):.2f}x, "
          f"min {errs.min():.2f}x, max {errs.max():.2f}x")
    print(f"tree bookkeeping: median {np.median([s for _, s in ratios]):.0f} samples/s (f itself is free here)")
    print("band = share of samples with |f| < 0.01 d (f is 1-Lipschitz: within that distance of the frontier)")


if __name__ == "__main__":
    main()
