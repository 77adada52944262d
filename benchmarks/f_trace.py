"""Times f inside the workers of a real ``blink`` run, for the benchmarks: the share of a run outside f measured in
the run itself, free of the VM's drift between two runs.

``install()`` runs in the CLI's process before its pool starts (``revision.blink_in(..., prelude=PRELUDE)``): it
wraps the chunk function the workers run, which then append one line per chunk to ``$BLINK_F_TRACE/<pid>.txt``:
the wall clock at its start and end (s since the epoch), the CPU seconds of the worker's thread, the steps. The
append itself falls outside the timed window, so it counts against the run.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from pipeline.oracle import parallel

_ORIGINAL = parallel._evaluate_chunk  # imported before install() anywhere: the library's own
PRELUDE = "import f_trace; f_trace.install()"


def traced(index, steps, gait, oracle, robot):
    wall, cpu = time.time(), time.thread_time()
    out = _ORIGINAL(index, steps, gait, oracle, robot)
    wall_end, cpu_end = time.time(), time.thread_time()
    with open(Path(os.environ["BLINK_F_TRACE"]) / f"{os.getpid()}.txt", "a") as fh:
        fh.write(f"{wall!r} {wall_end!r} {cpu_end - cpu!r} {steps.shape[0]}\n")
    return out


def install() -> None:
    """Make the library hand ``traced`` to its workers (this process only; the workers run the original in it)."""
    parallel._evaluate_chunk = traced


def read(folder: Path) -> dict[int, np.ndarray]:
    """Per worker pid, its chunks (k, 4): wall start, wall end, CPU s, steps."""
    return {int(p.stem): np.loadtxt(p, ndmin=2) for p in Path(folder).glob("*.txt")}
