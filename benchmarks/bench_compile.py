"""What numba compiles on a machine's first use, against a previous revision, in one run: each side in a new
process with an empty ``NUMBA_CACHE_DIR``, alternately, timing the first f (2 steps), then the import of the general
QP entry (``pipeline.mpc.dense_kernel``, compiled at import), then a first ``WalkSolver`` solve.

    python benchmarks/bench_compile.py [--baseline REV] [--rounds 2]

Default baseline: 7367722, the revision before the literal twins were removed (docs/architecture.md, "Typed
arguments between compiled functions"). Each side compiles everything from nothing: about 2-3 minutes a process.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from revision import REPO, alternate, worktree

BASELINE = "7367722"
PROBE = r"""
import json, time
import numpy as np
t0 = time.perf_counter()
from pipeline.oracle.feasibility import evaluate
from pipeline.params import SampleParams
from pipeline.sampling.uniform import chunk_steps, robot_box
box = robot_box(SampleParams())
evaluate(chunk_steps(11, 0, 2, np.array(box.lower), np.array(box.upper), 2))
t1 = time.perf_counter()
import pipeline.mpc.dense_kernel
t2 = time.perf_counter()
from pipeline.mpc.lmpc import LMPC, walk_plan
from pipeline.mpc.pldp import WalkSolver
from pipeline.params import LMPCParams
params = LMPCParams()
lmpc, plan = LMPC(params), walk_plan("straight", params)
qp = lmpc.qp(np.zeros((3, 2)), 0.0, plan)
WalkSolver(lmpc.Q, lmpc.G, warm=True, max_iter=2).solve(qp.p, qp.D_index, qp.D_coef, qp.lb, qp.ub)
t3 = time.perf_counter()
print(json.dumps({"first f": t1 - t0, "general entry import": t2 - t1, "first walk solve": t3 - t2}))
"""


def first_use(tree: Path) -> dict[str, float]:
    """Seconds of each first use, for the ``pipeline`` of ``tree``, compiled from an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        out = subprocess.run([sys.executable, "-c", PROBE], cwd=tree, capture_output=True, text=True,
                             env={**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": cache})
    if out.returncode != 0:
        raise SystemExit(f"the first-use probe failed in {tree}:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default=BASELINE, help="git revision to compare with")
    ap.add_argument("--rounds", type=int, default=2, help="processes per side, alternately")
    args = ap.parse_args()
    times: dict[str, list[dict[str, float]]] = {"previous": [], "current": []}
    with worktree(args.baseline) as tree:
        for r, who in alternate(args.rounds):
            times[who].append(first_use(tree if who == "previous" else REPO))
            print(f"round {r + 1} {who}: " + ", ".join(f"{k} {v:.1f} s" for k, v in times[who][-1].items()),
                  flush=True)
    print(f"medians of {args.rounds} processes per side, empty numba cache each:")
    for key in times["current"][0]:
        old = statistics.median(t[key] for t in times["previous"])
        new = statistics.median(t[key] for t in times["current"])
        print(f"  {key:22s} {args.baseline}: {old:6.1f} s   today: {new:6.1f} s   ({old / new:.2f}x)")
    old = statistics.median(sum(t.values()) for t in times["previous"])
    new = statistics.median(sum(t.values()) for t in times["current"])
    print(f"  {'all three':22s} {args.baseline}: {old:6.1f} s   today: {new:6.1f} s   ({old / new:.2f}x)")


if __name__ == "__main__":
    main()
