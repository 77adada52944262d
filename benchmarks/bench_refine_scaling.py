"""How the box tree's own cost grows with the number of samples, against the cost of f, in one run.

The tree's bookkeeping (pick leaves, farthest-point sampling, insert, split) does not depend on what f costs, so it
is timed with an analytic 4-D f of negligible cost up to N samples (default 100 000), at the refine batch of
params.yaml. The real f is timed on a few steps in the same run; the share of a refine run spent outside f is then
(tree + journal) / (tree + journal + f / jobs) per sample, with the journal write of a round (one small HDF5 file,
fsync) counted as if it were serial: an upper bound, since refine writes it in a thread during the next round.
``--measured`` also runs the tree once more with the workers simulated: each round sleeps f / jobs per point (the
main process waits on the workers with the GIL released, as `blink refine` does) while the round's journal file is
written by a thread as in `blink refine`; the wall time beyond the sleeps is the share outside f, measured.
``--real N`` measures it on a real run instead: ``blink sample --budget 5000`` then ``blink refine --budget N
--batch B`` (the 2010 rule, rounds of ``--batch`` points, ``--jobs`` workers) as a user runs them, its wall clock
from start to exit, then the same N new steps evaluated again by the same workers in chunks of up to 2 000 (the f
of the run itself, its dispatch negligible): the share outside f is 1 - (that time) / (the refine's wall clock),
everything the run does besides f counted (start, tree, journal, the rounds' dispatch and their wait for the slower
worker, the final file).

    python benchmarks/bench_refine_scaling.py [--samples 100000] [--batch 16] [--jobs 2] [--measured]
    python benchmarks/bench_refine_scaling.py --real 95000 [--batch 16] [--jobs 2]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.oracle.feasibility import evaluate  # noqa: E402
from pipeline.oracle.parallel import evaluate_parallel  # noqa: E402
from pipeline.params import SampleParams, gait_params, oracle_params  # noqa: E402
from pipeline.sampling import analytic  # noqa: E402
from pipeline.sampling.samples_file import batch_rows, write_rows  # noqa: E402
from pipeline.sampling.tree import refine  # noqa: E402
from pipeline.sampling.tree_file import SOURCE_TREE, read_tree  # noqa: E402
from pipeline.sampling.uniform import chunk_steps, robot_box  # noqa: E402

MARKS = (10_000, 20_000, 50_000, 100_000)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--measured", action="store_true", help="also measure the share with simulated workers")
    ap.add_argument("--real", type=int, default=0, metavar="N",
                    help="only measure a real `blink refine --budget N` from 5 000 uniform samples")
    args = ap.parse_args()
    if args.real:
        real(args.real, args.jobs, args.batch)
        return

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


def real(budget: int, jobs: int, batch: int) -> None:
    """The share outside f of a real ``blink refine --budget budget`` run (see the module docstring)."""
    repo = Path(__file__).resolve().parents[1]

    def blink(*args: str) -> float:
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", "from pipeline.cli import app; app()", *args], cwd=repo,
                              capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"blink {' '.join(args)} failed: {done.stderr.strip().splitlines()[-1:]}")
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        samples, out = Path(tmp) / "samples.h5", Path(tmp) / "tree.h5"
        blink("sample", "--budget", "5000", "--seed", "424250", "--out", str(samples), "--jobs", str(jobs))
        wall = blink("refine", "--rule", "tree2010", "--budget", str(budget), "--batch", str(batch), "--samples",
                     str(samples), "--out", str(out), "--jobs", str(jobs))
        rows = read_tree(out)[2]
    new = rows["x"][rows["source"] == SOURCE_TREE]
    gait, oracle = gait_params(repo / "params.yaml"), oracle_params(repo / "params.yaml")
    evaluate_parallel(new[:2 * jobs], gait, oracle, jobs=jobs, chunk_size=2)  # the workers started and warm
    t0 = time.perf_counter()
    again = evaluate_parallel(new, gait, oracle, jobs=jobs, chunk_size=max(1, min(2000, -(-new.shape[0] // jobs))))
    f_time = time.perf_counter() - t0
    same = np.array_equal(again.f, rows["f"][rows["source"] == SOURCE_TREE])
    print(f"blink refine --budget {budget} --batch {batch} from 5 000 uniform samples, {jobs} workers: {wall:.1f} s "
          f"({budget / wall:.0f} samples/s); the same {new.shape[0]} steps' f on the same workers in chunks of up to "
          f"2 000: {f_time:.1f} s (the same f: {same}); share of the run outside f {100 * (1 - f_time / wall):.1f} %")


if __name__ == "__main__":
    main()
