"""The evaluator as C (``blink export --format c``) against the Python evaluator, in one run on one core: time per
query of the compiled header (a loop over 1 000 000 steps held in memory, best of 5), of the Python evaluator's
single queries and of its batches (one core).

    python benchmarks/bench_c_export.py [--model MODEL.npz] [--steps TEST.h5] [--baseline REV]

Default model: the shipped release. ``--steps``: a samples file whose steps are timed too (e.g. planner steps).
``--baseline REV``: also the header that git revision's exporter writes for the same model (a temporary worktree,
in a subprocess), compiled the same way and timed alternately with today's, three times each; medians.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from pipeline.model import Evaluator, release_model
from pipeline.model.c_export import write_c_header
from pipeline.model.registry import release_folder
from pipeline.sampling.samples_file import read_samples

TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "model.h"
int main(int argc, char **argv)
{
    FILE *in;
    long n, i, r;
    double *x, acc = 0.0, best = 1e30;
    if (argc != 3) return 2;
    n = atol(argv[2]);
    x = malloc(sizeof(double) * MODEL_DIM * n);
    in = fopen(argv[1], "rb");
    if (!x || !in || fread(x, sizeof(double), MODEL_DIM * n, in) != (size_t)(MODEL_DIM * n)) return 1;
    for (r = 0; r < 5; ++r) {
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (i = 0; i < n; ++i) acc += model_feasible(x + MODEL_DIM * i);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        double s = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
        if (s < best) best = s;
    }
    printf("%.3f %.0f\n", 1e9 * best / n, acc);
    return 0;
}
"""


def compiled_timer(ev: Evaluator, folder: Path, header: Path | None = None) -> Path:
    """The timing program of ``header`` (default: today's header of ``ev``), built in ``folder``."""
    cc = shutil.which("cc")
    if cc is None:
        raise SystemExit("no C compiler (cc) on this machine")
    folder.mkdir(parents=True, exist_ok=True)
    if header is None:
        write_c_header(ev, folder / "model.h")
    else:
        shutil.copy(header, folder / "model.h")
    (folder / "timer.c").write_text(TIMER)
    subprocess.run([cc, "-std=c99", "-O2", "-o", str(folder / "timer"), str(folder / "timer.c"), "-lm"], check=True)
    return folder / "timer"


def time_timer(timer: Path, ev: Evaluator, steps: np.ndarray, folder: Path) -> float:
    """ns per query of a built timer on ``steps``, checked against the evaluator's answers."""
    np.ascontiguousarray(steps).tofile(folder / "steps.bin")
    out = subprocess.run([str(timer), str(folder / "steps.bin"), str(len(steps))], check=True,
                         capture_output=True, text=True).stdout.split()
    assert int(float(out[1])) == int(ev.feasible(steps).sum()) * 5  # the C answers are the evaluator's
    return float(out[0])


def c_ns_per_query(ev: Evaluator, steps: np.ndarray, folder: Path) -> float:
    return time_timer(compiled_timer(ev, folder), ev, steps, folder)


def previous_header(revision: str, model: str, folder: Path) -> Path:
    """The header ``revision``'s exporter writes for the evaluator file ``model``."""
    from revision import python_in, worktree  # here: the module imports as benchmarks.* too

    out = folder / "previous.h"
    with worktree(revision) as tree:
        python_in(tree, "-c", "import sys; from pipeline.model.evaluator import Evaluator; "
                  "from pipeline.model.c_export import write_c_header; "
                  "write_c_header(Evaluator.load(sys.argv[1]), sys.argv[2], name='model')", model, str(out))
    return out


def python_times(ev: Evaluator, steps: np.ndarray, singles: int = 20000) -> tuple[float, float]:
    """(ns per query of single calls (median), ns per query of a one-core batch (best of 5))."""
    numba.set_num_threads(1)
    ev.predict(steps[:10])
    times = np.empty(singles)
    for i in range(singles):
        t0 = time.perf_counter()
        ev.feasible(steps[i % len(steps)])
        times[i] = time.perf_counter() - t0
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        ev.feasible(steps)
        best = min(best, time.perf_counter() - t0)
    return 1e9 * float(np.median(times)), 1e9 * best / len(steps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None, help="evaluator file (default: the shipped release)")
    ap.add_argument("--steps", default=None, help="a samples file whose steps are timed too")
    ap.add_argument("--baseline", default=None, help="git revision whose header is timed beside today's")
    args = ap.parse_args()
    ev = release_model() if args.model is None else Evaluator.load(args.model)
    if args.baseline:
        from revision import alternate

        model = str(Path(args.model).resolve()) if args.model else str(release_folder("talos_step") / "talos_step.npz")
        steps = ev.lower + (ev.upper - ev.lower) * np.random.default_rng(0).random((1_000_000, ev.dim))
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            timers = {"previous": compiled_timer(ev, tmp / "previous", previous_header(args.baseline, model, tmp)),
                      "current": compiled_timer(ev, tmp / "current")}
            times: dict[str, list[float]] = {"previous": [], "current": []}
            for _, who in alternate(3):
                times[who].append(time_timer(timers[who], ev, steps, tmp))
        old, new = np.median(times["previous"]), np.median(times["current"])
        print(f"uniform steps, C: {args.baseline}'s header {old:.1f} ns per query, today's {new:.1f} ns "
              f"({old / new:.2f}x); medians of 3 alternate runs, each the best of 5 loops over 1 000 000 steps")
        return
    sets = {"uniform": ev.lower + (ev.upper - ev.lower) * np.random.default_rng(0).random((1_000_000, ev.dim))}
    if args.steps:
        sets["test file"] = read_samples(args.steps)[1]["x"]
    with tempfile.TemporaryDirectory() as tmp:
        for label, steps in sets.items():
            c = c_ns_per_query(ev, steps, Path(tmp))
            single, batch = python_times(ev, steps)
            print(f"{label:9s} C {c:7.1f} ns per query | Python single {single:7.0f} ns ({single / c:5.1f}x the C), "
                  f"Python batch on one core {batch:6.1f} ns per step ({batch / c:4.2f}x)", flush=True)


if __name__ == "__main__":
    main()
