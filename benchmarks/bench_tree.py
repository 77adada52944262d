"""Samplers against plain uniform sampling, on analytic functions with known frontiers (issue #12's check: does a
sampler reach uniform sampling's sign error with less than half of uniform's budget?).

For every function and budget n: uniform sampling with n samples, and each rule with n / 2: the paper's box tree
``tree2010``, the Lipschitz ``straddle`` rule (``pipeline.sampling.straddle``), uncertainty sampling ``active``
(``pipeline.sampling.active``: 500 uniform samples, then rounds of 10 % from uniform pools of 20 n). The sign error
on 20 000 independent uniform test points is measured with two classifiers of the samples: the nearest sample's
sign, ``certified_sign`` (the neighbour whose Lipschitz certificate is strongest, with L estimated from the
samples, the same for every sampler), and scikit-learn's HistGradientBoostingClassifier (defaults) fitted on the
samples' sign. A row passes (certified / boosted) when the rule at n / 2 has the smaller error.
``--functions held_out`` (the default) are the functions no sampler was tuned on; ``tuned`` the ones the box tree's
settings were chosen on.

    python benchmarks/bench_tree.py [--functions held_out tuned] [--dims 4] [--budgets 2000 4000 8000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pipeline.sampling import analytic
from pipeline.sampling.active import active_refine
from pipeline.sampling.straddle import certified_sign, straddle_refine
from pipeline.sampling.tree import BoxTree, nearest_sample_sign, refine

SETS = {"held_out": analytic.HELD_OUT, "tuned": analytic.FUNCTIONS}


def _errors(tree: BoxTree, test: np.ndarray, truth: np.ndarray) -> tuple[float, float, float]:
    """Sign errors on ``test`` of three readings of the samples: nearest sample, certified sign, boosted trees."""
    from sklearn.ensemble import HistGradientBoostingClassifier

    hgb = HistGradientBoostingClassifier(random_state=0).fit(tree.X, tree.y > 0) if len(set(tree.y > 0)) > 1 else None
    boosted = float(np.mean((hgb.predict(test) if hgb is not None else np.full(len(test), tree.y[0] > 0)) != truth))
    return (float(np.mean(nearest_sample_sign(tree, test) != truth)),
            float(np.mean(certified_sign(tree, test) != truth)), boosted)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--functions", nargs="+", default=["held_out"], choices=sorted(SETS))
    ap.add_argument("--dims", type=int, nargs="+", default=[4])
    ap.add_argument("--budgets", type=int, nargs="+", default=[2000, 4000, 8000])
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rules = {
        "tree2010": lambda f, d, n: refine(f, np.zeros(d), np.ones(d), n, rho_boost=0.5, batch=16, seed=args.seed),
        "straddle": lambda f, d, n: straddle_refine(f, np.zeros(d), np.ones(d), n, batch=16, seed=args.seed),
        "active": lambda f, d, n: active_refine(f, np.zeros(d), np.ones(d), n, seed=args.seed, initial=min(n, 500),
                                                pool=20 * n, min_batch=100),
    }
    print("sign error (nearest sample / certified sign / boosted trees); each rule with half of uniform's budget")
    header = f"{'function':12s} {'d':>2s} {'n':>6s} | {'uniform n':>22s} | " + " | ".join(
        f"{name + ' n/2':>22s} {'pass':>7s}" for name in rules)
    print(header)
    print("-" * len(header))
    passed = {name: [] for name in rules}
    passed_boosted = {name: [] for name in rules}
    speed = {name: [] for name in rules}
    for set_name in args.functions:
        for d in args.dims:
            test = np.random.default_rng(12345).random((20000, d))
            for name, make in SETS[set_name].items():
                f = make(d)
                truth = f(test) > 0
                for n in args.budgets:
                    u = np.random.default_rng(args.seed + 1000).random((n, d))
                    uniform = BoxTree(np.zeros(d), np.ones(d))
                    uniform.insert(u, f(u))
                    nn_u, cert_u, hgb_u = _errors(uniform, test, truth)
                    cells = []
                    for rule, run in rules.items():
                        t0 = time.perf_counter()
                        tree = run(f, d, n // 2)
                        speed[rule].append((n // 2) / (time.perf_counter() - t0))
                        nn, cert, boosted = _errors(tree, test, truth)
                        passed[rule].append(cert < cert_u)
                        passed_boosted[rule].append(boosted < hgb_u)
                        marks = f"{'yes' if cert < cert_u else 'NO'}/{'yes' if boosted < hgb_u else 'NO'}"
                        cells.append(f"{nn:.4f}/{cert:.4f}/{boosted:.4f} {marks:>7s}")
                    print(f"{name:12s} {d:2d} {n:6d} | {nn_u:.4f}/{cert_u:.4f}/{hgb_u:.4f} | " + " | ".join(cells),
                          flush=True)
    for rule in rules:
        print(f"{rule}: {sum(passed[rule])} of {len(passed[rule])} rows reach uniform's certified-sign error at half "
              f"its budget, {sum(passed_boosted[rule])} its boosted-trees error; bookkeeping median "
              f"{np.median(speed[rule]):.0f} samples/s (f itself is free here)")


if __name__ == "__main__":
    main()
