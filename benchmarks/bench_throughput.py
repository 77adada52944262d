"""Samples per second of `blink sample` and `blink refine` on this machine, against a previous revision, in one run.

Both command lines run as a user runs them (2 workers by default, a fresh output file each time), the previous
revision from a temporary git worktree, alternately, so that both see the same machine: ``sample --budget N`` (the
pool's start and the final file included), then ``refine`` from those samples with each rule asked for. An untimed
tiny run of each command first fills each revision's numba cache (a worktree starts without one). Printed:
the rate each run reports, the median per command, the ratio, and whether both revisions wrote the same samples
(x identical, max |f - f_previous|).

    python benchmarks/bench_throughput.py [--budget 10000] [--refine 5000] [--rules tree2010,active]
        [--baseline REV] [--repeats 2] [--jobs 2]
"""

from __future__ import annotations

import argparse
import re
import statistics
import tempfile
from pathlib import Path

import numpy as np

from pipeline.sampling.samples_file import read_samples
from pipeline.sampling.tree_file import read_tree

REPO = Path(__file__).resolve().parents[1]
BASELINE = "e71d965"  # the last commit before this benchmark's f (session 7's end)
RATE = re.compile(r"([0-9.]+) samples/s\s*$")


def blink(tree: Path, workdir: Path, *args: str) -> float:
    """Run ``blink ARGS`` with the pipeline of ``tree`` in ``workdir``; the samples/s it reports on its last line."""
    from revision import blink_in  # here, so that the module imports as benchmarks.bench_throughput too

    stdout, _ = blink_in(tree, workdir, *args)
    match = RATE.search(stdout.strip().splitlines()[-1])
    if match is None:
        raise SystemExit(f"no rate in the output of blink {' '.join(args)}: {stdout[-200:]}")
    return float(match.group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=10000, help="samples of `blink sample`")
    ap.add_argument("--refine", type=int, default=5000, help="new samples of each `blink refine`")
    ap.add_argument("--rules", default="tree2010,active", help="refine rules, comma-separated")
    ap.add_argument("--baseline", default=BASELINE, help="git revision to compare with")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    rules = [r for r in args.rules.split(",") if r]
    rates: dict[tuple[str, str], list[float]] = {}
    from revision import worktree  # here, so that the module imports as benchmarks.bench_throughput too

    with tempfile.TemporaryDirectory() as tmp, worktree(args.baseline) as tree:
        tmp = Path(tmp)
        for name, cwd in (("previous", tree), ("current", REPO)):  # untimed: fill each revision's numba cache
            warm = tmp / f"warm_{name}"
            warm.mkdir()
            blink(cwd, warm, "sample", "--budget", str(4 * args.jobs), "--seed", "1", "--out", str(warm / "s.h5"),
                  "--jobs", str(args.jobs))
            for rule in rules:
                blink(cwd, warm, "refine", "--rule", rule, "--budget", str(4 * args.jobs), "--samples",
                      str(warm / "s.h5"), "--out", str(warm / f"t_{rule}.h5"), "--jobs", str(args.jobs))
        for repeat in range(args.repeats):
            order = [("previous", tree), ("current", REPO)]
            for name, cwd in order if repeat % 2 == 0 else order[::-1]:
                out = tmp / f"{name}{repeat}"
                out.mkdir()
                jobs = ["--jobs", str(args.jobs)]
                samples = out / "samples.h5"
                rates.setdefault((name, "sample"), []).append(
                    blink(cwd, out, "sample", "--budget", str(args.budget), "--seed", "424250", "--out", str(samples),
                          *jobs))
                for rule in rules:
                    rates.setdefault((name, f"refine {rule}"), []).append(
                        blink(cwd, out, "refine", "--rule", rule, "--budget", str(args.refine), "--samples",
                              str(samples), "--out", str(out / f"tree_{rule}.h5"), *jobs))
                print(f"repeat {repeat} {name:8s} " + ", ".join(
                    f"{cmd} {vals[-1]:.1f}/s" for (n, cmd), vals in rates.items() if n == name), flush=True)
        previous, current = tmp / "previous0", tmp / "current0"
        x_old, x_new = read_samples(previous / "samples.h5")[1], read_samples(current / "samples.h5")[1]
        same = [f"sample: x identical {np.array_equal(x_old['x'], x_new['x'])}, "
                f"max |f - f_previous| {np.abs(x_old['f'] - x_new['f']).max():.1e}"]
        for rule in rules:
            t_old = read_tree(previous / f"tree_{rule}.h5")[2]
            t_new = read_tree(current / f"tree_{rule}.h5")[2]
            same.append(f"refine {rule}: x identical {np.array_equal(t_old['x'], t_new['x'])}")
    print(f"{args.jobs} workers, sample --budget {args.budget}, refine --budget {args.refine} from those samples; "
          f"median of {args.repeats} runs each:")
    for cmd in ["sample", *(f"refine {r}" for r in rules)]:
        old, new = statistics.median(rates[("previous", cmd)]), statistics.median(rates[("current", cmd)])
        print(f"  {cmd:16s} {args.baseline}: {old:6.1f} samples/s   current: {new:6.1f} samples/s  -> {new / old:.2f}x")
    print("  same samples: " + "; ".join(same))


if __name__ == "__main__":
    main()
