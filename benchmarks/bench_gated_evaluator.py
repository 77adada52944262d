"""Query speed of evaluator files side by side in one run (one core): single queries and batches, on uniform steps
of the step box and on the steps of a test file (e.g. a planner-relevant set, where more queries fall in the gate's
exact leaves), with the share of queries each file answers with its classifier's trees.

    python benchmarks/bench_gated_evaluator.py NAME=MODEL.npz [NAME=MODEL.npz ...] [--steps TEST.h5]

The first file is the baseline of the printed ratios.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.model.evaluator import Evaluator  # noqa: E402
from pipeline.model.leaf_models import locate  # noqa: E402
from pipeline.sampling.samples_file import read_samples  # noqa: E402


def speed(ev: Evaluator, steps: np.ndarray, singles: int = 20000) -> tuple[float, float]:
    """(batch steps per s, median single-query time in us)."""
    ev.predict(steps[:10])
    ev.predict(steps[0])
    t0 = time.perf_counter()
    ev.predict(steps)
    batch = steps.shape[0] / (time.perf_counter() - t0)
    times = np.empty(singles)
    for i in range(singles):
        q = steps[i % steps.shape[0]]
        t1 = time.perf_counter()
        ev.predict(q)
        times[i] = time.perf_counter() - t1
    return batch, 1e6 * float(np.median(times))


def exact_share(ev: Evaluator, steps: np.ndarray) -> float:
    a = ev.arrays()
    leaf = a["leaf_row"][locate(a["split_dim"], a["split_value"], a["children"], steps)]
    return float(np.mean(a["leaf_exact"][leaf] > 0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+", help="NAME=PATH")
    ap.add_argument("--steps", default=None, help="a samples file whose steps are queried too")
    args = ap.parse_args()
    models = [(spec.partition("=")[0], Evaluator.load(spec.partition("=")[2])) for spec in args.models]
    sets = {"uniform": None}
    if args.steps:
        sets["test file"] = read_samples(args.steps)[1]["x"]
    rows = {}
    for set_name in sets:
        for name, ev in models:
            steps = sets[set_name]
            if steps is None:
                steps = ev.lower + (ev.upper - ev.lower) * np.random.default_rng(0).random((1_000_000, 4))
            batch, single = speed(ev, steps)
            rows[(set_name, name)] = (batch, single)
            base_batch, base_single = rows[(set_name, models[0][0])]
            share = exact_share(ev, steps)
            print(f"{set_name:9s} {name:12s} batch {batch / 1e6:6.2f} M steps/s ({batch / base_batch:5.2f}x), single "
                  f"{single:5.2f} us ({single / base_single:5.2f}x), answered by the trees {100 * share:5.1f} %",
                  flush=True)


if __name__ == "__main__":
    main()
