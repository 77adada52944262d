"""The active-learning baseline of issue #12: pool-based uncertainty sampling (Lewis and Gale, SIGIR 1994) with an
off-the-shelf classifier (scikit-learn's HistGradientBoostingClassifier), walking every chosen step with the real f.
The same procedure as ``refine.rule: active`` (:mod:`pipeline.sampling.active`, whose classifier it calls), as a
standalone script with its own resumable ``.npz``.

From the first ``--initial`` samples of a uniform samples file (the same start as the other samplers), each round
fits the classifier on every sample so far, draws a fresh uniform pool of ``--pool`` steps of the step box (seed
``--seed`` + round), walks the ``batch`` steps of the pool the classifier is least sure about (smallest |log-odds|)
and adds them; ``batch`` is a tenth of the samples so far (at least 1 000), so the rounds stay few at 100 000.
Results go to an ``.npz`` (x, f, lower, upper, and the settings) after every round; a rerun with the same settings
resumes from it. ``benchmarks/bench_models.py`` reads it as a training file (``al=OUT.npz:N``).

    python benchmarks/active_learning.py --samples data/samples.h5 --budget 100000 --out al.npz [--jobs 2]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from pipeline import params as params_mod
from pipeline.oracle.parallel import evaluate_parallel
from pipeline.sampling.active import uncertainty_order
from pipeline.sampling.samples_file import read_samples


def save(path: Path, X, f, lower, upper, settings: dict) -> None:
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, x=X, f=f, lower=lower, upper=upper, settings=json.dumps(settings, sort_keys=True))
    os.replace(tmp, path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", required=True, help="uniform samples file (blink sample)")
    ap.add_argument("--initial", type=int, default=5000)
    ap.add_argument("--budget", type=int, default=100000, help="total walked samples, initial included")
    ap.add_argument("--pool", type=int, default=200000)
    ap.add_argument("--seed", type=int, default=4242)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--params", default=None, help="gait and oracle parameters (default params.yaml)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    identity, samples = read_samples(args.samples)
    lower, upper = np.array(identity["lower"]), np.array(identity["upper"])
    gait, oracle = params_mod.gait_params(args.params), params_mod.oracle_params(args.params)
    if identity["gait"] != params_mod.as_dict(gait):
        raise SystemExit(f"{args.samples} was made with other gait parameters than {args.params or 'params.yaml'}")
    settings = {k: getattr(args, k) for k in ("samples", "initial", "pool", "seed")}
    out = Path(args.out)
    X, f = samples["x"][: args.initial], samples["f"][: args.initial]
    if out.exists():
        with np.load(out, allow_pickle=False) as old:
            if json.loads(str(old["settings"])) != settings:
                raise SystemExit(f"{out} was made with other settings; remove it or pick another --out")
            X, f = old["x"], old["f"]
    while X.shape[0] < args.budget:
        t0 = time.perf_counter()
        batch = min(max(1000, X.shape[0] // 10), args.budget - X.shape[0])
        # the pool's seed is (seed, samples so far): a resumed run draws the pools an uninterrupted one draws
        pool = lower + (upper - lower) * np.random.default_rng([args.seed, X.shape[0]]).random((args.pool, lower.size))
        pick = uncertainty_order(X, f, pool)[:batch]
        t1 = time.perf_counter()
        values = evaluate_parallel(pool[pick], gait, oracle, jobs=args.jobs, chunk_size=-(-batch // args.jobs)).f
        X, f = np.vstack([X, pool[pick]]), np.r_[f, values]
        save(out, X, f, lower, upper, settings)
        walk = time.perf_counter() - t1
        print(f"{X.shape[0]:7d} samples (+{batch}; fit and pick {t1 - t0:5.1f} s, walk {walk:5.1f} s); picked "
              f"feasible {np.mean(values > 0):.3f}", flush=True)


if __name__ == "__main__":
    main()
