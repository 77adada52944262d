"""Does the 2010 tree lose accuracy when each round is proposed one round behind (``refine.lookahead``)?

Both variants at the same budget and seed, paired; the plain rule in rounds of 16 (params.yaml's), lookahead in rounds
of ``--batch`` (default 16; 64 fills the workers with less per-round overhead, ``bench_refine_scaling.py --real``):

* analytic (default): every function of ``analytic.FUNCTIONS`` (the tree's settings were chosen on them) and
  ``analytic.HELD_OUT``, in ``--dims``, at ``--budgets``, for ``--seeds``. The sign error on 20 000 uniform test
  points (seed 12345, never a sampler's) read by the nearest sample and by boosted trees (scikit-learn's
  HistGradientBoostingClassifier, defaults), as in ``bench_tree.py``. Printed: each pair, then per reading the
  median error ratio (lookahead / plain), how often each variant has the smaller error, and a two-sided sign test;
* ``--real N``: the real f. 5 000 uniform samples (seed 424250), then N from the tree with and without lookahead
  for each of ``--seeds`` (``blink refine`` as a user runs it, 2 workers, each timed; the seeds' spread is the
  yardstick of a difference), and 20 000 fresh uniform test steps of seed 770011
  (never used for training or any choice). Boosted trees fitted on each tree's samples: precision, NPV and recall
  with 95 % Wilson intervals on the test steps.

    python benchmarks/bench_lookahead.py [--batch 16] [--dims 4] [--budgets 2000 8000] [--seeds 1 2 3]
    python benchmarks/bench_lookahead.py --real 20000 [--batch 16] [--seeds 1 2 3] [--jobs 2]
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np

from pipeline.sampling import analytic
from pipeline.sampling.tree import BoxTree, nearest_sample_sign, refine

TEST_SEED = 12345
REAL_TEST_SEED = 770011


def _boosted(X: np.ndarray, positive: np.ndarray):
    from sklearn.ensemble import HistGradientBoostingClassifier

    return HistGradientBoostingClassifier(random_state=0).fit(X, positive)


def _errors(tree: BoxTree, test: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """Sign errors on ``test`` of the nearest sample and of boosted trees fitted on the samples."""
    positive = tree.y > 0
    boosted = _boosted(tree.X, positive).predict(test) if 0 < positive.sum() < positive.size else \
        np.full(test.shape[0], positive[0])
    return float(np.mean(nearest_sample_sign(tree, test) != truth)), float(np.mean(boosted != truth))


def sign_test(wins: int, losses: int) -> float:
    """Two-sided exact sign test p-value of ``wins`` against ``losses`` (ties dropped)."""
    n = wins + losses
    if n == 0:
        return 1.0
    k = min(wins, losses)
    return min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n)


def analytic_part(args) -> None:
    functions = {**analytic.FUNCTIONS, **analytic.HELD_OUT}
    print(f"sign error, nearest sample / boosted trees; plain 2010 tree (rounds of 16) against lookahead (rounds of "
          f"{args.batch}), same budget and seed")
    print(f"{'function':15s} {'d':>2s} {'n':>6s} {'seed':>4s} | {'plain':>15s} | {'lookahead':>15s}")
    pairs: list[tuple[float, float, float, float]] = []
    for d in args.dims:
        test = np.random.default_rng(TEST_SEED).random((20000, d))
        for name, make in functions.items():
            f = make(d)
            truth = f(test) > 0
            for n in args.budgets:
                for seed in args.seeds:
                    plain = _errors(refine(f, np.zeros(d), np.ones(d), n, batch=16, seed=seed), test, truth)
                    ahead = _errors(refine(f, np.zeros(d), np.ones(d), n, batch=args.batch, seed=seed,
                                           lookahead=True), test, truth)
                    pairs.append((*plain, *ahead))
                    print(f"{name:15s} {d:2d} {n:6d} {seed:4d} | {plain[0]:.4f} / {plain[1]:.4f} | "
                          f"{ahead[0]:.4f} / {ahead[1]:.4f}", flush=True)
    table = np.array(pairs)
    for k, reading in enumerate(("nearest sample", "boosted trees")):
        plain, ahead = table[:, k], table[:, 2 + k]
        better, worse = int(np.sum(ahead < plain)), int(np.sum(ahead > plain))
        ratio = np.median(ahead[plain > 0] / plain[plain > 0])
        print(f"{reading}: median error ratio lookahead / plain {ratio:.3f} over {len(pairs)} pairs; lookahead "
              f"smaller in {better}, larger in {worse}, equal in {len(pairs) - better - worse}; sign test p = "
              f"{sign_test(better, worse):.2f}; mean error {plain.mean():.4f} plain, {ahead.mean():.4f} lookahead")


def real_part(budget: int, jobs: int, seeds: list[int], batch: int) -> None:
    from revision import REPO, blink_in  # here, so that the module imports as benchmarks.* too

    from pipeline.model.metrics import confusion
    from pipeline.oracle.parallel import evaluate_parallel
    from pipeline.params import gait_params, oracle_params, robot_params
    from pipeline.sampling.tree_file import read_tree

    params = REPO / "params.yaml"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        samples = tmp / "samples.h5"
        blink_in(REPO, tmp, "sample", "--budget", "5000", "--seed", "424250", "--out", str(samples), "--jobs",
                 str(jobs))
        runs = {}
        for seed in seeds:
            for label, flag, rounds in (("plain", "--no-lookahead", 16), ("lookahead", "--lookahead", batch)):
                out = tmp / f"{label}_{seed}.h5"
                _, wall = blink_in(REPO, tmp, "refine", "--rule", "tree2010", "--budget", str(budget), "--batch",
                                   str(rounds), "--seed", str(seed), "--samples", str(samples), "--out", str(out),
                                   "--jobs", str(jobs), flag)
                _, nodes, rows = read_tree(out)
                runs[label, seed] = (rows, wall)
    lower, upper = nodes.lower[0], nodes.upper[0]  # the root box: the robot's step box
    test = lower + (upper - lower) * np.random.default_rng(REAL_TEST_SEED).random((20000, lower.size))
    true_f = evaluate_parallel(test, gait_params(params), oracle_params(params), jobs=jobs, chunk_size=500,
                               robot=robot_params(params).name).f
    print(f"real f: 5 000 uniform samples + {budget} from the 2010 tree (plain in rounds of 16, lookahead in rounds of "
          f"{batch}; {jobs} workers); 20 000 fresh "
          f"uniform test steps of seed {REAL_TEST_SEED}, {100 * np.mean(true_f > 0):.1f} % feasible; boosted trees "
          "on each tree's samples")
    for (label, seed), (rows, wall) in runs.items():
        model = _boosted(rows["x"], rows["f"] > 0)
        c = confusion(true_f, model.predict_proba(test)[:, 1] - 0.5)
        print(f"  {label:9s} tree seed {seed}: blink refine {wall:.1f} s ({budget / wall:.0f} samples/s); "
              f"{c.summary()}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dims", type=int, nargs="+", default=[4])
    ap.add_argument("--budgets", type=int, nargs="+", default=[2000, 8000])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3], help="the trees' seeds")
    ap.add_argument("--real", type=int, default=0, metavar="N", help="the real f with N samples from the tree")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--batch", type=int, default=16, help="lookahead's rounds (the plain rule's are 16)")
    args = ap.parse_args()
    if args.real:
        real_part(args.real, args.jobs, args.seeds, args.batch)
    else:
        analytic_part(args)


if __name__ == "__main__":
    main()
