"""Query speed of evaluator files side by side in one run: single queries, and batches of 1 000 000 steps on one
core and on every core (best of 5 each), on uniform steps of the step box and on the steps of a test file (e.g. a
planner-relevant set, where more queries fall in the gate's exact leaves), with the share of queries each file
answers with its classifier's trees.

    python benchmarks/bench_gated_evaluator.py NAME=MODEL.npz [NAME=MODEL.npz ...] [--steps TEST.h5] [--root]
    python benchmarks/bench_gated_evaluator.py release=pipeline/model/releases/talos_step/0.4.0/talos_step.npz --root
    python benchmarks/bench_gated_evaluator.py yaw=pipeline/model/releases/talos_step_yaw/0.5.0/talos_step_yaw.npz \
        --baseline 90e292c [--rounds 3]

The first file is the baseline of the printed ratios. ``--root`` puts first, as the baseline, the first file with
every batch query descending the gate from its root (e71d965's gate kernel, copied here); its exact leaves and
single queries are the current ones. ``--baseline REV`` times the same files with the evaluator of a git revision
(a temporary worktree, in a subprocess), alternately with the current one, ``--rounds`` times, and prints the
medians side by side: an evaluator change measured against the previous one on the same machine in the same run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numba
import numpy as np

from pipeline.model import evaluator as evaluator_module
from pipeline.model.evaluator import GATE_BLOCK, Evaluator, _leaf_value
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


@numba.njit(cache=True)
def previous_predict(points, box, nodes, split_value, leaves, out):  # pragma: no cover - compiled
    """The gate kernel of e71d965 (every descent from the root), kept as the baseline of ``--root``: f_hat of the
    gate into out, GATE_BLOCK queries at a time; NaN where the leaf is exact (``_exact`` fills
    those); returns the number of non-finite queries (their out is -inf). The tables are packed
    (:meth:`Evaluator._pack`) because a call's cost grows with its array arguments, and a single query in a certain
    box should not pay for twelve.

    points (n, d); box (2, d) lower and upper; nodes (m, 4) int32 (split_dim or, at a leaf, its kind; left; right;
    row of a polynomial leaf); split_value (m,) (a constant leaf's value at the leaf); leaves (L', 1 + 2 d + P)
    (unused, center, inv_half_width, coef) of the polynomial leaves."""
    n, d = points.shape
    node = np.zeros(GATE_BLOCK, dtype=np.int64)
    live = np.zeros(GATE_BLOCK, dtype=np.bool_)
    bad = 0
    for start in range(0, n, GATE_BLOCK):
        count = min(GATE_BLOCK, n - start)
        for j in range(count):
            x = points[start + j]
            live[j] = False
            finite, inside = True, True
            for i in range(d):
                if not np.isfinite(x[i]):
                    finite = False
                elif not (box[0, i] <= x[i] <= box[1, i]):
                    inside = False
            out[start + j] = -np.inf
            if not finite:
                bad += 1
            elif inside:
                node[j] = 0
                live[j] = True
        moved = True
        while moved:
            moved = False
            for j in range(count):
                at = node[j]
                if live[j] and nodes[at, 1] >= 0:
                    node[j] = nodes[at, 1 + (points[start + j, nodes[at, 0]] >= split_value[at])]
                    moved = True
        for j in range(count):
            if live[j]:
                out[start + j] = _leaf_value(points[start + j], node[j], nodes, split_value, leaves)
    return bad



@numba.njit(cache=True, parallel=True)
def previous_predict_parallel(points, box, nodes, split_value, leaves, out):  # pragma: no cover - compiled
    n = points.shape[0]
    chunks = (n + 4095) // 4096
    bad = np.zeros(chunks, dtype=np.int64)
    for c in numba.prange(chunks):
        lo, hi = c * 4096, min(n, (c + 1) * 4096)
        bad[c] = previous_predict(points[lo:hi], box, nodes, split_value, leaves, out[lo:hi])
    return bad.sum()


class RootDescent(Evaluator):
    """``ev`` answering batches with :func:`previous_predict` (the gate descended from its root, no jump table)."""

    def __init__(self, ev: Evaluator):  # noqa: D107 - a view of ev, not a load
        self.__dict__.update(ev.__dict__)

    def _batch(self, arr: np.ndarray) -> np.ndarray:
        out = np.empty(arr.shape[0])
        parallel = arr.shape[0] >= evaluator_module.PARALLEL_MIN and numba.get_num_threads() > 1
        if (previous_predict_parallel if parallel else previous_predict)(arr, *self._args, out):
            raise ValueError("queries must be finite numbers")
        if self._has_exact:
            (evaluator_module._exact_parallel if parallel else evaluator_module._exact)(arr, out, *self._exact_args)
        return out


def exact_share(ev: Evaluator, steps: np.ndarray) -> float:
    a = ev.arrays()
    leaf = a["leaf_row"][locate(a["split_dim"], a["split_value"], a["children"], steps)]
    return float(np.mean(a["leaf_exact"][leaf] > 0))


def steps_of(ev: Evaluator, steps_file: str | None) -> np.ndarray:
    """The queried steps: 1 000 000 uniform steps of the model's box (seed 0), or the steps of a samples file."""
    if steps_file:
        return read_samples(steps_file)[1]["x"]
    return ev.lower + (ev.upper - ev.lower) * np.random.default_rng(0).random((1_000_000, ev.dim))


def against_revision(specs: list[str], steps_file: str | None, revision: str, rounds: int) -> None:
    """Each file timed with ``revision``'s evaluator and with the current one, alternately, ``rounds`` times."""
    specs = [f"{s.partition('=')[0]}={Path(s.partition('=')[2]).resolve()}" for s in specs]
    extra = ["--steps", str(Path(steps_file).resolve())] if steps_file else []
    from revision import alternate, python_in, worktree  # here: the module imports as benchmarks.* too

    times: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
    with worktree(revision) as tree:
        for r, who in alternate(rounds):
            if who == "previous":
                answers = json.loads(python_in(tree, __file__, "--serve", *specs, *extra).strip().splitlines()[-1])
            else:
                answers = {spec.partition("=")[0]: speed(ev, steps_of(ev, steps_file)) for spec in specs
                           for ev in [Evaluator.load(spec.partition("=")[2])]}
            for name, answer in answers.items():
                times.setdefault((name, who), []).append(tuple(answer))
            if len(times.get((name, "previous"), [])) == len(times.get((name, "current"), [])):
                print(f"round {r + 1} of {rounds} done", flush=True)
    print(f"{'steps file' if steps_file else 'uniform steps'}; median of {rounds} rounds; previous = {revision}")
    for spec in specs:
        name = spec.partition("=")[0]
        old = [statistics.median(v) for v in zip(*times[(name, "previous")])]
        new = [statistics.median(v) for v in zip(*times[(name, "current")])]
        print(f"{name:12s} batch on one core {old[0] / 1e6:6.2f} -> {new[0] / 1e6:6.2f} M steps/s "
              f"({new[0] / old[0]:4.2f}x); on {numba.config.NUMBA_NUM_THREADS} cores {old[1] / 1e6:6.2f} -> "
              f"{new[1] / 1e6:6.2f} M steps/s ({new[1] / old[1]:4.2f}x); single {old[2]:5.2f} -> {new[2]:5.2f} us "
              f"({old[2] / new[2]:4.2f}x)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+", help="NAME=PATH")
    ap.add_argument("--steps", default=None, help="a samples file whose steps are queried too")
    ap.add_argument("--root", action="store_true", help="baseline: the first file without its jump table")
    ap.add_argument("--baseline", default=None, help="git revision whose evaluator is timed beside the current one")
    ap.add_argument("--rounds", type=int, default=3, help="alternate rounds with --baseline")
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)  # the --baseline subprocess
    args = ap.parse_args()
    if args.serve:
        print(json.dumps({spec.partition("=")[0]: speed(ev, steps_of(ev, args.steps)) for spec in args.models
                          for ev in [Evaluator.load(spec.partition("=")[2])]}))
        return
    if args.baseline:
        if args.root or args.rounds < 1:
            ap.error("--baseline takes no --root, and --rounds must be at least 1")
        against_revision(args.models, args.steps, args.baseline, args.rounds)
        return
    models = [(spec.partition("=")[0], Evaluator.load(spec.partition("=")[2])) for spec in args.models]
    if args.root:
        models.insert(0, (f"{models[0][0]}/root", RootDescent(models[0][1])))
    rows = {}
    for set_name, steps_file in [("uniform", None)] + ([("test file", args.steps)] if args.steps else []):
        for name, ev in models:
            steps = steps_of(ev, steps_file)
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
