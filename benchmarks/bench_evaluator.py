"""Latency of the compact evaluator (single query and batch, one core), beside one real f evaluation measured in
the same run, and beside the numpy reference implementation of the same model.

    python benchmarks/bench_evaluator.py [--model models/talos_step.npz]

Without a model file (before `blink export`), a model fitted on an analytic 4-D function is used: the cost of a
query depends on the tree depth and the polynomial, not on what was learned.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.model.evaluator import Evaluator, write_evaluator  # noqa: E402
from pipeline.oracle.feasibility import evaluate  # noqa: E402


def _analytic_model(path: Path) -> Path:
    from pipeline.model.leaf_models import evaluator_arrays, fit_leaf_models
    from pipeline.sampling import analytic
    from pipeline.sampling.tree import refine

    lo, hi = np.array([-0.45, -0.05, -0.45, -0.05]), np.array([0.45, 0.55, 0.45, 0.55])
    ball = analytic.ball(4)
    tree = refine(lambda x: ball((x - lo) / (hi - lo)), lo, hi, 20000, batch=64, seed=0)
    nodes = tree.node_arrays()
    write_evaluator(path, evaluator_arrays(fit_leaf_models(nodes, tree.X, tree.y), nodes), {"dim": 4, "threshold": 0.0,
                                                                                              "variant": "lsq"})
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=Path("models/talos_step.npz"))
    ap.add_argument("--repeats", type=int, default=50000)
    args = ap.parse_args()
    path = args.model if args.model.exists() else _analytic_model(Path(tempfile.mkdtemp()) / "analytic.npz")
    ev = Evaluator.load(path)
    rng = np.random.default_rng(0)
    queries = ev.lower + (ev.upper - ev.lower) * rng.random((100_000, ev.dim))
    ev.predict(queries[0])
    single = []
    for i in range(args.repeats):
        q = queries[i % len(queries)]
        t0 = time.perf_counter()
        ev.feasible(q)
        single.append(time.perf_counter() - t0)
    ev.predict(queries[:10])
    t0 = time.perf_counter()
    ev.predict(queries)
    batch = len(queries) / (time.perf_counter() - t0)
    evaluate(queries[:1])
    t0 = time.perf_counter()
    evaluate(queries[:5])
    oracle = (time.perf_counter() - t0) / 5
    med = statistics.median(single)
    print(f"model {path} ({ev})")
    print(f"single query   : median {med * 1e6:.2f} us, p99 {np.percentile(single, 99) * 1e6:.2f} us (target < 5 us; "
          f"2010 C++: 9 us, paper: 300 us)")
    print(f"batch          : {batch / 1e6:.1f} M steps/s on one core (target > 2 M steps/s)")
    print(f"real f (oracle): {oracle * 1e3:.1f} ms per step -> the evaluator is {oracle / med:,.0f}x faster")


if __name__ == "__main__":
    main()
