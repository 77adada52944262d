"""How the box tree's own cost grows with the number of samples, against the cost of f, in one run.

The tree's bookkeeping (pick leaves, farthest-point sampling, insert, split) does not depend on what f costs, so it
is timed with an analytic 4-D f of negligible cost up to N samples (default 100 000), at the refine batch of
params.yaml. The real f is timed on a few steps in the same run; the tree's and the journal's share of a refine run
is then (tree + journal) / (tree + journal + f / jobs) per sample, the journal write of a round (one small .npz
file, fsync) counted as if it were serial: a bound on those two only (a real run also dispatches each round and
waits for its slower worker: ``--real``).
``--measured`` also runs the tree once more with the workers simulated: each round sleeps f / jobs per point (the
main process waits on the workers with the GIL released, as `blink refine` does) while the round's journal file is
written by a thread as in `blink refine`; the wall time beyond the sleeps is the share outside f of that model.
``--real N`` measures it on a real run instead: ``blink sample --budget 5000`` then ``blink refine --budget N
--batch B`` (the 2010 rule, rounds of ``--batch`` points, ``--jobs`` workers) as a user runs them, in a temporary
folder (the refine's figure goes there), timed from start to exit; then the same N new steps evaluated again on a
new pool of as many workers, in chunks of up to 500 (the f of the run itself, its dispatch negligible, its last
chunk's wait about a point of the share; refused unless it gives the run's f; needs at least 2 workers, since with
one the CLI evaluates in its own process). The share outside f is 1 - (that time) / (the run's time), over the
whole command (imports, the pool's start, the tree, the journal, the rounds' dispatch and their wait for the slower
worker, the final file, the figure) and over the run's own clock (its summary line: from reading the samples to the
final file).

    python benchmarks/bench_refine_scaling.py [--samples 100000] [--batch 16] [--jobs 2] [--measured]
    python benchmarks/bench_refine_scaling.py --real 95000 [--batch 16] [--jobs 2] [--lookahead]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import re
import resource
import tempfile
import time
from pathlib import Path

_USER_THREADS = os.environ.get("OMP_NUM_THREADS")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.oracle.feasibility import evaluate  # noqa: E402
from pipeline.oracle.parallel import evaluate_parallel  # noqa: E402
from pipeline.params import SampleParams, gait_params, oracle_params, robot_params  # noqa: E402
from pipeline.sampling import analytic  # noqa: E402
from pipeline.sampling.samples_file import batch_rows, write_round  # noqa: E402
from pipeline.sampling.tree import refine  # noqa: E402
from pipeline.sampling.tree_file import ROUND_SCHEMA, SOURCE_TREE, read_tree  # noqa: E402
from pipeline.sampling.uniform import chunk_steps, robot_box  # noqa: E402

MARKS = (10_000, 20_000, 50_000, 100_000)
RUN_SECONDS = re.compile(r"; ([0-9.]+) s, [0-9.]+ samples/s(?:;|\s*$)", re.MULTILINE)
"""The seconds on the last line of ``blink refine`` (its summary: from reading the samples to the final file)."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--measured", action="store_true", help="also measure the share with simulated workers")
    ap.add_argument("--lookahead", action="store_true", help="with --real: refine --lookahead (each round proposed "
                    "while the previous one is evaluated)")
    ap.add_argument("--real", type=int, default=0, metavar="N",
                    help="only measure a real `blink refine --budget N` from 5 000 uniform samples")
    args = ap.parse_args()
    if args.real:
        real(args.real, args.jobs, args.batch, args.lookahead)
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
            write_round(Path(tmp) / f"round_{r:07d}.npz", ROUND_SCHEMA, rows)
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
    print(f"{'samples':>8s} {'tree s (cum.)':>14s} {'tree ms/sample':>15s} {'tree+journal':>12s} {'max RSS MB':>11s}")
    prev_n, prev_t = 0, 0.0
    for m in marks:
        t, rss = seen[m]
        per = (t - prev_t) / (m - prev_n)  # marginal cost per sample in this stretch
        outside = (per + journal_per_sample) / (per + journal_per_sample + f_wall)
        print(f"{m:8d} {t:14.1f} {per * 1e3:15.3f} {100 * outside:11.1f} % {rss:11.0f}")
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
            pending.append(writer.submit(write_round, Path(tmp) / f"round_{len(seen)}_{time.monotonic_ns()}.npz",
                                         ROUND_SCHEMA, rows))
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
        print(f"{m:8d} samples: outside the simulated f {100 * outside:5.1f} % of the wall time since the line above")
        prev_wall, prev_slept = wall, sl


def real(budget: int, jobs: int, batch: int, lookahead: bool = False) -> None:
    """The share outside f of a real ``blink refine --budget budget`` run (see the module docstring)."""
    import f_trace  # here, so that the module imports as benchmarks.* too
    from revision import REPO, blink_in

    if jobs < 2:  # one worker: the CLI evaluates in its own process, the second pass would run in this one's
        raise SystemExit("--real needs --jobs 2 or more")

    if _USER_THREADS is None:  # set above for this process's own timings; the CLI and both pools get the user's
        del os.environ["OMP_NUM_THREADS"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        samples, out = tmp / "samples.h5", tmp / "tree.h5"
        blink_in(REPO, tmp, "sample", "--budget", "5000", "--seed", "424250", "--out", str(samples), "--jobs",
                 str(jobs))
        trace = tmp / "f_trace"
        trace.mkdir()
        said, wall = blink_in(REPO, tmp, "refine", "--rule", "tree2010", "--budget", str(budget), "--batch",
                              str(batch), "--samples", str(samples), "--out", str(out), "--jobs", str(jobs),
                              *(["--lookahead"] if lookahead else []), prelude=f_trace.PRELUDE,
                              env={"BLINK_F_TRACE": str(trace)})
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        own = RUN_SECONDS.search(said)  # the run's own clock: from its start to the final file, no imports or figure
        rows = read_tree(out)[2]
        chunks = f_trace.read(trace)
    new = rows["x"][rows["source"] == SOURCE_TREE]
    params = REPO / "params.yaml"
    gait, oracle, robot = gait_params(params), oracle_params(params), robot_params(params).name
    for _ in range(2):  # every worker started and warm: 4 x jobs chunks of 10 steps
        evaluate_parallel(new[:40 * jobs], gait, oracle, jobs=jobs, chunk_size=10, robot=robot)
    t0 = time.perf_counter()
    again = evaluate_parallel(new, gait, oracle, jobs=jobs, chunk_size=min(500, -(-new.shape[0] // jobs)), robot=robot)
    f_time = time.perf_counter() - t0
    if not np.array_equal(again.f, rows["f"][rows["source"] == SOURCE_TREE]):
        raise SystemExit("the steps evaluated again gave another f than the run's: not the same work")
    flag = " --lookahead" if lookahead else ""
    print(f"blink refine --budget {budget} --batch {batch}{flag} from 5 000 uniform samples, {jobs} workers: "
          f"{wall:.1f} s from start to exit ({budget / wall:.0f} samples/s), peak memory of a process "
          f"{peak_mb:.0f} MB; the same "
          f"{new.shape[0]} steps' f on a new pool of {jobs} workers in chunks of up to 500: {f_time:.1f} s "
          f"({f_time / new.shape[0] * jobs * 1e3:.2f} ms a step on a worker; the same f as the run's)")
    print(f"  share of the run outside f: {100 * (1 - f_time / wall):.1f} % from start to exit"
          + (f", {100 * (1 - f_time / float(own.group(1))):.1f} % of its own clock ({float(own.group(1)):.1f} s: "
             "from reading the samples to the final file)" if own else
             "; the run's own clock not found on its summary line"))
    # The same share from f timed inside the run's own workers: no second run, so no drift of the VM between the two.
    table = np.concatenate(list(chunks.values()))
    if int(table[:, 3].sum()) != new.shape[0]:
        raise SystemExit(f"the workers' trace holds {int(table[:, 3].sum())} steps, the run {new.shape[0]}")
    f_wall, f_cpu = (table[:, 1] - table[:, 0]).sum() / jobs, table[:, 2].sum() / jobs
    idle = [float(c[:, 1].max() - c[:, 0].min() - (c[:, 1] - c[:, 0]).sum()) for c in chunks.values()]
    clock = float(own.group(1)) if own else wall
    print(f"  f timed in the run's own {len(chunks)} workers ({table.shape[0]} chunks): {f_wall:.1f} s of wall clock "
          f"({f_wall / new.shape[0] * jobs * 1e3:.2f} ms a step), {f_cpu:.1f} s of CPU a worker; outside f "
          f"{100 * (1 - f_wall / clock):.1f} % of the run's {'own ' if own else ''}clock by the wall clock in f, "
          f"{100 * (1 - f_cpu / clock):.1f} % by its CPU; each worker idle {', '.join(f'{i:.1f}' for i in idle)} s "
          "between its first and last chunk")


if __name__ == "__main__":
    main()
