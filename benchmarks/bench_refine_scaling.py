"""How the box tree's own cost grows with the number of samples, against the cost of f, in one run.

The tree's bookkeeping (pick leaves, farthest-point sampling, insert, split) does not depend on what f costs, so it
is timed with an analytic 4-D f of negligible cost up to N samples (default 100 000), at the refine batch of
params.yaml. The real f is timed on a few steps in the same run; the share of a refine run spent outside f is then
(tree + journal) / (tree + journal + f / jobs) per sample, with the journal write of a round (one small HDF5 file,
fsync) counted as if it were serial: an upper bound, since refine writes it in a thread during the next round.
``--measured`` also runs the tree once more with the workers simulated: each round sleeps f / jobs per point (the
main process waits on the workers with the GIL released, as `blink refine` does) while the round's journal file is
written by a thread as in `blink refine`; the wall time beyond the sleeps is the share outside f, measured.

    python benchmarks/bench_refine_scaling.py [--samples 100000] [--batch 16] [--jobs 2] [--measured]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import resource
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.oracle.feasibility import evaluate  # noqa: E402
from pipeline.params import SampleParams  # noqa: E402
from pipeline.sampling import analytic  # noqa: E402
from pipeline.sampling.samples_file import batch_rows, write_rows  # noqa: E402
from pipeline.sampling.tree import refine  # noqa: E402
from pipeline.sampling.uniform import chunk_steps, robot_box  # noqa: E402

MARKS = (10_000, 20_000, 50_000, 100_000)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--measured", action="store_true", help="also measure the share with simulated workers")
    args = ap.parse_args()

    box = robot_box(SampleParams())  # Talos's step box
    steps = chunk_steps(11, 0, 60, np.array(box.lower), np.array(box.upper), 60)
    evaluate(steps[:2])
    t0 = time.perf_counter()
    batch = evaluate(steps)
    f_cost = (time.perf_counter() - t0) / len(steps)
    with tempfile.TemporaryDirectory() as tmp:
        rows = batch_rows(evaluate(steps[: args.batch]))
        t0 = time.perf_counter()
        for r in range(20):
            write_rows(Path(tmp) / f"round_{r:07d}.h5", "blink.tree.round", rows)
        journal = (time.perf_counter() - t0) / 20
    del batch

    marks = [m for m in MARKS if m <= args.samples] or [args.samples]
    seen: dict[int, tuple[float, float]] = {}
    start = time.perf_counter()

    def on_round(tree, index, points, values):
        n = tree.X.shape[0]
        for m in marks:
            if n >= m and m not in seen:
                seen[m] = (time.perf_counter() - start, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)

    refine(analytic.ball(4), np.zeros(4), np.ones(4), args.samples, batch=args.batch, seed=0, on_round=on_round)
    f_wall = f_cost / args.jobs
    journal_per_sample = journal / args.batch
    print(f"f: {f_cost * 1e3:.2f} ms per step on one core ({f_wall * 1e3:.2f} ms per sample with {args.jobs} workers); "
          f"journal write {journal * 1e3:.2f} ms per round of {args.batch}")
    print(f"{'samples':>8s} {'tree s (cum.)':>14s} {'tree ms/sample':>15s} {'outside f':>10s} {'max RSS MB':>11s}")
    prev_n, prev_t = 0, 0.0
    for m in marks:
        t, rss = seen[m]
        per = (t - prev_t) / (m - prev_n)  # marginal cost per sample in this stretch
        outside = (per + journal_per_sample) / (per + journal_per_sample + f_wall)
        print(f"{m:8d} {t:14.1f} {per * 1e3:15.3f} {100 * outside:9.1f} % {rss:11.0f}")
        prev_n, prev_t = m, t
    if args.measured:
        measured(args, f_wall, rows, marks)


def measured(args, f_wall: float, rows: dict, marks: list[int]) -> None:
    """The tree with its rounds' f replaced by a sleep of f / jobs per point and the journal written by a thread."""
    ball = analytic.ball(4)
    writer = concurrent.futures.ThreadPoolExecutor(max_workers=1)
    pending: list = []
    slept = [0.0]
    seen: dict[int, tuple[float, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        def f(points):
            t0 = time.perf_counter()
            time.sleep(f_wall * points.shape[0])
            slept[0] += time.perf_counter() - t0
            while pending:
                pending.pop().result()
            pending.append(writer.submit(write_rows, Path(tmp) / f"round_{len(seen)}_{time.monotonic_ns()}.h5",
                                         "blink.tree.round", rows))
            return ball(points)

        def on_round(tree, index, points, values):
            for m in marks:
                if tree.X.shape[0] >= m and m not in seen:
                    seen[m] = (time.perf_counter() - start, slept[0])

        start = time.perf_counter()
        refine(f, np.zeros(4), np.ones(4), args.samples, batch=args.batch, seed=0, on_round=on_round)
        writer.shutdown(wait=True)
    print(f"measured with simulated workers ({f_wall * 1e3:.2f} ms per point per round) and the journal thread:")
    prev_wall, prev_slept = 0.0, 0.0
    for m in marks:
        wall, sl = seen[m]
        outside = 1.0 - (sl - prev_slept) / (wall - prev_wall)
        print(f"{m:8d} samples: outside f {100 * outside:5.1f} % of the wall time since the previous line")
        prev_wall, prev_slept = wall, sl


if __name__ == "__main__":
    main()
