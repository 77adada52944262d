"""Query speed of evaluator files side by side in one run: single queries, and batches of 1 000 000 steps on one
core and on every core (best of 5 each), on uniform steps of the step box and on the steps of a test file (e.g. a
planner-relevant set, where more queries fall in the gate's exact leaves), with the share of queries each file
answers with its classifier's trees.

    python benchmarks/bench_gated_evaluator.py NAME=MODEL.npz [NAME=MODEL.npz ...] [--steps TEST.h5] [--root]
    python benchmarks/bench_gated_evaluator.py release=pipeline/model/releases/talos_step/0.4.0/talos_step.npz --root

The first file is the baseline of the printed ratios. ``--root`` puts first, as the baseline, the first file with
every batch query descending the gate from its root (the kernels before the jump table).
"""

from __future__ import annotations

import argparse
import copy
import time

import numba
import numpy as np

from pipeline.model.evaluator import Evaluator
from pipeline.model.leaf_models import locate
from pipeline.sampling.samples_file import read_samples


def best_batch(ev: Evaluator, steps: np.ndarray, threads: int, repeats: int = 5) -> float:
    """Steps per second of one batch call on ``threads`` cores, best of ``repeats``."""
    numba.set_num_threads(threads)
    ev.predict(steps)
    best = min(_timed(ev, steps) for _ in range(repeats))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return steps.shape[0] / best


def _timed(ev: Evaluator, steps: np.ndarray) -> float:
    t0 = time.perf_counter()
    ev.predict(steps)
    return time.perf_counter() - t0


def speed(ev: Evaluator, steps: np.ndarray, singles: int = 20000) -> tuple[float, float, float]:
    """(batch steps per s on one core, on every core, median single-query time in us)."""
    ev.predict(steps[:10])
    ev.predict(steps[0])
    one, every = best_batch(ev, steps, 1), best_batch(ev, steps, numba.config.NUMBA_NUM_THREADS)
    times = np.empty(singles)
    for i in range(singles):
        q = steps[i % steps.shape[0]]
        t1 = time.perf_counter()
        ev.predict(q)
        times[i] = time.perf_counter() - t1
    return one, every, 1e6 * float(np.median(times))


def root_descent(ev: Evaluator) -> Evaluator:
    """``ev`` with a jump table whose every cell starts at the root: batch queries descend the whole gate."""
    out = copy.copy(ev)
    jump, *grid = ev._batch_args[-4:]
    out._batch_args = (*ev._batch_args[:-4], np.zeros_like(jump), *grid)
    return out


def exact_share(ev: Evaluator, steps: np.ndarray) -> float:
    a = ev.arrays()
    leaf = a["leaf_row"][locate(a["split_dim"], a["split_value"], a["children"], steps)]
    return float(np.mean(a["leaf_exact"][leaf] > 0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+", help="NAME=PATH")
    ap.add_argument("--steps", default=None, help="a samples file whose steps are queried too")
    ap.add_argument("--root", action="store_true", help="baseline: the first file without its jump table")
    args = ap.parse_args()
    models = [(spec.partition("=")[0], Evaluator.load(spec.partition("=")[2])) for spec in args.models]
    if args.root:
        models.insert(0, (f"{models[0][0]}/root", root_descent(models[0][1])))
    sets = {"uniform": None}
    if args.steps:
        sets["test file"] = read_samples(args.steps)[1]["x"]
    rows = {}
    for set_name in sets:
        for name, ev in models:
            steps = sets[set_name]
            if steps is None:
                steps = ev.lower + (ev.upper - ev.lower) * np.random.default_rng(0).random((1_000_000, 4))
            batch, every, single = speed(ev, steps)
            rows[(set_name, name)] = (batch, single)
            base_batch, base_single = rows[(set_name, models[0][0])]
            share = exact_share(ev, steps)
            print(f"{set_name:9s} {name:12s} batch {batch / 1e6:6.2f} M steps/s on one core "
                  f"({batch / base_batch:5.2f}x), {every / 1e6:6.2f} M steps/s on "
                  f"{numba.config.NUMBA_NUM_THREADS} cores, single "
                  f"{single:5.2f} us ({single / base_single:5.2f}x), answered by the trees {100 * share:5.1f} %",
                  flush=True)


if __name__ == "__main__":
    main()
