"""How much the main process's own work slows f in the workers: rounds of 16 evaluated on the warm pool with one
round queued ahead (as ``blink refine --lookahead`` hands them), while a thread of this process runs a load beside
them, each load in turn.

Loads: ``none``; ``python`` (a pure-Python loop, one core's worth of CPU without memory traffic); ``memory``
(arithmetic over a 32 MB array, streaming memory); ``tree-like`` (a few milliseconds of numpy over 50 000-element
arrays every 20 ms, about what the tree does between rounds). f is timed inside the workers
(``benchmarks/f_trace.py``): its wall clock a step, which includes being descheduled, and its CPU a step, which
grows only when f itself runs slower (caches, memory bandwidth). Ratios are against the ``none`` load of the same
repeat.

    python benchmarks/bench_worker_interference.py [--steps 2000] [--repeats 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

LOADS = ("none", "python", "memory", "tree-like")


def _load(kind: str, stop: threading.Event) -> None:
    big = np.random.default_rng(0).random(4_000_000) if kind == "memory" else None
    small = np.random.default_rng(1).random(50_000)
    while not stop.is_set():
        if kind == "python":
            total = 0
            for i in range(20_000):
                total += i
        elif kind == "memory":
            big.sum()
            big * 2.0
        elif kind == "tree-like":
            for _ in range(15):
                np.flatnonzero(small < 0.5)
                small * 1.5
            time.sleep(0.02)
        else:
            time.sleep(0.05)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    trace = Path(tempfile.mkdtemp(prefix="f_trace_"))
    os.environ["BLINK_F_TRACE"] = str(trace)  # before the pool starts: its workers inherit it
    import f_trace

    f_trace.install()
    from pipeline.oracle import parallel
    from pipeline.params import SampleParams, gait_params, oracle_params
    from pipeline.sampling.uniform import robot_box

    params = Path(__file__).resolve().parents[1] / "params.yaml"
    gait, oracle = gait_params(params), oracle_params(params)
    box = robot_box(SampleParams())
    lower, upper = np.array(box.lower), np.array(box.upper)
    steps = lower + (upper - lower) * np.random.default_rng(5150).random((args.steps, lower.size))
    parallel.evaluate_parallel(steps[:40], gait, oracle, jobs=2, chunk_size=10)  # workers started and warm
    print(f"{args.steps} uniform steps in rounds of 16 on 2 warm workers, one round queued ahead; f timed inside "
          "the workers")
    for repeat in range(args.repeats):
        baseline = None
        for kind in LOADS:
            for old in trace.glob("*.txt"):
                old.unlink()
            stop = threading.Event()
            beside = threading.Thread(target=_load, args=(kind, stop))
            beside.start()
            t0 = time.perf_counter()
            waiting = None
            for i in range(0, args.steps, 16):
                queued = parallel.submit_parallel(steps[i: i + 16], gait, oracle, jobs=2, chunk_size=8)
                if waiting is not None:
                    waiting.result()
                waiting = queued
            waiting.result()
            wall = time.perf_counter() - t0
            stop.set()
            beside.join()
            table = np.concatenate(list(f_trace.read(trace).values()))
            in_wall = 1e3 * (table[:, 1] - table[:, 0]).sum() / args.steps
            in_cpu = 1e3 * table[:, 2].sum() / args.steps
            baseline = baseline or (in_wall, in_cpu)
            print(f"  repeat {repeat + 1}, load {kind:9s}: {wall / args.steps * 2e3:.2f} ms a step a worker overall; "
                  f"in f {in_wall:.2f} ms wall ({in_wall / baseline[0]:.2f}x), {in_cpu:.2f} ms CPU "
                  f"({in_cpu / baseline[1]:.2f}x)", flush=True)


if __name__ == "__main__":
    main()
