"""PLDP's general entry (:mod:`pipeline.mpc.dense`) on other controllers' QP sequences, against quadprog, DAQP and
ProxQP in one run.

    python benchmarks/bench_general_qp.py [--folder data/qpsets] [--repeats 15] [--out FILE.json] [--floor]
                                          [--numba-entry]

The sequences (:mod:`pipeline.mpc.qpsets`: Wieber's LIPM walking MPC, sagittal N = 16 and planar N = 16 / 30, a
wheeled-inverted-pendulum balancing MPC with 50 inputs, with and without a terminal equality) are read from
``--folder`` (written there on the first run, HDF5). Every solver gets each QP in its own input form, built
before the clock starts: quadprog the one-sided rows (equalities first), DAQP and ProxQP the double-sided rows
(ProxQP: equalities apart). Per QP the best of ``--repeats`` calls is kept; a sequence's time is the sum.
PLDP runs as ``solve_qp`` cold (its solver of (Q, A) built by an untimed first call: the factor and row pairing
are reused along a sequence; the first call itself is timed apart), ``solve_qp`` warm-started from the
previous QP's Solution, and ``DenseSolver.solve`` warm (no cache lookup). Ratios are quadprog's time over each
solver's; "worst cold" is the smallest per-QP ratio of PLDP cold (>= 1: at least as fast on every QP).
Repeating a warm call of QP k leaves the solver's kept working-set factor (:mod:`pipeline.mpc.dual`) on QP k's
own final working set, where in a sequence it holds QP k-1's, the warm start's guess itself: the repeats reuse only
the two sets' common prefix, so the warm times are, if anything, pessimistic.

``--floor`` times instead where a warm ``solve_qp`` call goes, on the sequence's QP of fewest and of most warm
iterations: the compiled kernel called in a compiled loop (no Python), the C entry's call from Python (its checks,
the kernel, the Solution and its arrays made in C), the same C entry with a kernel that returns at once (a floor of
this API however fast the kernel), ``DenseSolver.solve``, ``solve_qp``, the kernel through numba's dispatcher (the
entry of a build without a C compiler) and quadprog, each the best of 5 loops of 2 000 calls.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import daqp
import numpy as np
import proxsuite
import quadprog

from pipeline.mpc.dense import DenseSolver, _stacked, cached_solver, solve_qp
from pipeline.mpc.pldp import Solution
from pipeline.mpc.qpsets import lipm, wip
from pipeline.mpc.qpsets.qpfile import read_qp_sequence, write_qp_sequence

GENERATORS = {
    "lipm_sagittal_N16": lambda: lipm.sagittal_walk(N=16),
    "lipm_planar_N16": lambda: lipm.planar_walk(N=16),
    "lipm_planar_N30": lambda: lipm.planar_walk(N=30),
    "wip_balance_N50": lambda: wip.balance(),
    "wip_balance_N50_terminal": lambda: wip.balance(terminal=True),
}


def sequences(folder: Path) -> list:
    out = []
    for name, make in GENERATORS.items():
        path = folder / f"{name}.h5"
        if not path.exists():
            write_qp_sequence(make(), path)
        out.append(read_qp_sequence(path))
    return out


def best_time(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def native_forms(problem) -> dict:
    """Each solver's input built once: quadprog (P, -q, C^T, b, meq), the double-sided rows, ProxQP's split."""
    P, q, rows, lo, hi, kinds = _stacked(problem)
    kinds = np.array(kinds)
    eq = kinds == "A"
    ineq_lo, ineq_hi = np.isfinite(lo) & ~eq, np.isfinite(hi) & ~eq
    C = np.vstack([rows[eq], rows[ineq_lo], -rows[ineq_hi]])
    b = np.concatenate([lo[eq], lo[ineq_lo], -hi[ineq_hi]])
    return dict(P=P, q=q, rows=rows, lo=lo, hi=hi, quadprog=(P, -q, np.ascontiguousarray(C.T), b, int(eq.sum())),
                eq=eq, prox_C=rows[~eq], prox_l=np.where(np.isfinite(lo[~eq]), lo[~eq], -1e20),
                prox_u=np.where(np.isfinite(hi[~eq]), hi[~eq], 1e20), prox_A=rows[eq] if eq.any() else None,
                prox_b=lo[eq] if eq.any() else None,
                daqp_lo=np.where(np.isfinite(lo), lo, -1e30), daqp_hi=np.where(np.isfinite(hi), hi, 1e30),
                daqp_sense=np.where(eq, 5, 0).astype(np.int32))


def proxqp(form: dict, warm: dict | None):
    n = form["q"].size
    n_eq = 0 if form["prox_A"] is None else form["prox_A"].shape[0]
    qp = proxsuite.proxqp.dense.QP(n, n_eq, form["prox_C"].shape[0])
    qp.settings.eps_abs = 1e-9
    qp.settings.max_iter = 10000
    qp.settings.verbose = False
    # infeasibility detected at 1e-8, not the default 1e-4: warm-started from the previous QP's point, ProxQP
    # declared 6 of the 30 feasible planar N = 30 QPs primal infeasible (objectives up to 4e7 off); none at 1e-8
    qp.settings.eps_primal_inf = qp.settings.eps_dual_inf = 1e-8
    qp.init(form["P"], form["q"], form["prox_A"], form["prox_b"], form["prox_C"], form["prox_l"], form["prox_u"])
    if warm is not None:
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START
        qp.solve(warm["x"], warm["y"], warm["z"])
    else:
        qp.solve()
    return qp.results


def run(seq, repeats: int) -> dict:
    forms = [native_forms(seq.problem(k)) for k in range(len(seq))]
    names = ["quadprog", "daqp", "proxqp", "proxqp_warm", "pldp_cold", "pldp_warm", "pldp_solver_warm"]
    times = {name: [] for name in names}
    objective = {name: [] for name in names}
    first_call = []
    previous = previous_prox = None
    for f in forms:
        def obj(x, f=f):
            return float(0.5 * x @ f["P"] @ x + f["q"] @ x)
        quadprog_x = quadprog.solve_qp(*f["quadprog"])[0]
        times["quadprog"].append(best_time(lambda f=f: quadprog.solve_qp(*f["quadprog"]), repeats))
        objective["quadprog"].append(obj(quadprog_x))
        args = (f["P"], f["q"], f["rows"], f["daqp_hi"], f["daqp_lo"], f["daqp_sense"])
        times["daqp"].append(best_time(lambda args=args: daqp.solve(*args), repeats))
        objective["daqp"].append(obj(np.asarray(daqp.solve(*args)[0])))
        times["proxqp"].append(best_time(lambda f=f: proxqp(f, None), repeats))
        objective["proxqp"].append(obj(np.array(proxqp(f, None).x)))
        warm_prox = None if previous_prox is None else previous_prox
        times["proxqp_warm"].append(best_time(lambda f=f, w=warm_prox: proxqp(f, w), repeats))
        res = proxqp(f, warm_prox)
        objective["proxqp_warm"].append(obj(np.array(res.x)))
        previous_prox = dict(x=np.array(res.x), y=np.array(res.y), z=np.array(res.z))
        # PLDP: the solver of (Q, A) is built by the first call of a new (Q, A) (timed apart, once per matrix)
        t0 = time.perf_counter()
        solver = DenseSolver(f["P"], f["rows"])
        first_call.append(time.perf_counter() - t0)
        cached_solver(f["P"], f["rows"])
        times["pldp_cold"].append(best_time(lambda f=f: solve_qp(f["P"], f["q"], f["rows"], f["lo"], f["hi"]),
                                            repeats))
        objective["pldp_cold"].append(obj(solve_qp(f["P"], f["q"], f["rows"], f["lo"], f["hi"])))
        times["pldp_warm"].append(best_time(
            lambda f=f, w=previous: solve_qp(f["P"], f["q"], f["rows"], f["lo"], f["hi"], warm_start=w), repeats))
        times["pldp_solver_warm"].append(best_time(
            lambda f=f, w=previous, s=solver: s.solve(f["q"], f["lo"], f["hi"], warm_start=w), repeats))
        sol = solve_qp(f["P"], f["q"], f["rows"], f["lo"], f["hi"], warm_start=previous, return_solution=True)
        objective["pldp_warm"].append(obj(sol.u))
        objective["pldp_solver_warm"].append(obj(solver.solve(f["q"], f["lo"], f["hi"], warm_start=previous).u))
        previous = sol
    ref = np.array(objective["quadprog"])
    t_ref = np.array(times["quadprog"])
    out = {"name": seq.name, "n": seq.n, "rows": int(forms[0]["rows"].shape[0]), "qps": len(seq),
           "first_call_us": 1e6 * float(np.median(first_call)), "solvers": {}}
    for name in names:
        t = np.array(times[name])
        err = np.abs(np.array(objective[name]) - ref) / np.maximum(np.abs(ref), 1e-300)
        out["solvers"][name] = {"total_us": 1e6 * float(t.sum()), "ratio": float(t_ref.sum() / t.sum()),
                                "worst_ratio": float(np.min(t_ref / t)), "max_rel_objective_error": float(err.max())}
    return out


def floor(seq) -> None:
    """Where a warm ``solve_qp`` call goes (see the module docstring), printed."""
    forms = [native_forms(seq.problem(k)) for k in range(len(seq))]
    solver = DenseSolver(forms[0]["P"], forms[0]["rows"])
    solutions, previous = [], None
    for f in forms:
        previous = solver.solve(f["q"], f["lo"], f["hi"], warm_start=previous)
        solutions.append(previous)
    iterations = [s.iterations for s in solutions[1:]]
    for k in sorted({1 + int(np.argmin(iterations)), 1 + int(np.argmax(iterations))}):
        t = _floor_times(solver, forms[k], solutions[k - 1])
        line = (f"  QP {k} ({solutions[k].iterations} dual iterations, {solutions[k].active.size} active): kernel "
                f"{t['kernel']:.2f} us")
        if "entry" in t:
            line += (f", + C entry {t['entry'] - t['kernel']:.2f} (alone, a kernel that returns at once: "
                     f"{t['entry_alone']:.2f})")
        line += (f", DenseSolver.solve {t['solve']:.2f}, solve_qp {t['solve_qp']:.2f} us; numba's dispatcher call "
                 f"{t['dispatcher']:.2f} us; quadprog {t['quadprog']:.2f} us ({t['quadprog'] / t['solve_qp']:.2f}x; "
                 f"5x needs {t['quadprog'] / 5:.2f} us)")
        print(line)


def _floor_times(solver, f: dict, w) -> dict:
    """us per call, best of 5 loops of 2 000: the kernel in a compiled loop (with solve_qp's check of (Q, A)), the
    C entry's call from Python, a C entry whose kernel returns at once, DenseSolver.solve, solve_qp, the kernel
    through numba's dispatcher, quadprog."""
    import numba

    from pipeline.mpc import dense
    from pipeline.mpc.dense import _NO_START
    from pipeline.mpc.dense_kernel import DESCRIPTOR_FIELDS, _solve

    @numba.njit
    def loop(calls, consts, index, Q, A, p, lb, ub, rows, sides, max_iter, tol, out_f, out_i):
        total = 0
        for _ in range(calls):
            total += _solve(consts, index, True, Q, A, p, lb, ub, np.empty(0), rows, sides, max_iter, True, tol,
                            True, out_f, out_i)[2]
        return total

    @numba.cfunc(numba.int64(numba.types.CPointer(numba.int64), numba.float64))
    def returns_at_once(descriptor, tol):  # k = 0 (the descriptor's as the C entry fills it): an empty working set
        numba.carray(descriptor, len(DESCRIPTOR_FIELDS))
        return 0

    out_f, out_i = np.empty(solver.n + solver._cap), np.empty(2 * solver._cap, dtype=np.int64)
    P, q, rows, lo, hi = f["P"], f["q"], f["rows"], f["lo"], f["hi"]
    cached = cached_solver(P, rows)
    args = (cached._consts, cached._index, P, rows, q, lo, hi, w.active, w.sides, cached._max_iter, cached.tol,
            out_f, out_i)
    fns = {"kernel": lambda calls: loop(calls, *args)}
    if dense._entry is not None:
        entry = cached._entry
        alone = dense._entry.Entry(cached._consts.copy(), cached._index.copy(), cached._max_iter, cached.tol,
                                   returns_at_once.address, Solution)

        def entry_call(calls):
            for _ in range(calls):
                entry.solve(True, P, rows, q, lo, hi, w, True)

        def entry_alone(calls):
            for _ in range(calls):
                alone.solve(True, P, rows, q, lo, hi, w, True)

        fns.update(entry=entry_call, entry_alone=entry_alone)

    def solve(calls):
        for _ in range(calls):
            cached.solve(q, lo, hi, warm_start=w)

    def solve_qp_call(calls):
        for _ in range(calls):
            solve_qp(P, q, rows, lo, hi, warm_start=w)

    def dispatcher(calls):
        for _ in range(calls):
            _solve(cached._consts, cached._index, True, P, rows, q, lo, hi, _NO_START, w.active, w.sides,
                   cached._max_iter, True, cached.tol, True, out_f, out_i)

    def reference(calls):
        for _ in range(calls):
            quadprog.solve_qp(*f["quadprog"])

    fns.update(solve=solve, solve_qp=solve_qp_call, dispatcher=dispatcher, quadprog=reference)
    times = {}
    for name, fn in fns.items():
        fn(1)
        times[name] = 1e6 * min(_timed(fn, 2000) for _ in range(5)) / 2000
    return times


def _timed(fn, calls: int) -> float:
    t0 = time.perf_counter()
    fn(calls)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folder", type=Path, default=Path("data/qpsets"))
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--floor", action="store_true", help="where a warm call goes, instead of the comparison")
    parser.add_argument("--numba-entry", action="store_true",
                        help="PLDP through numba's dispatcher, as an install without a C compiler")
    args = parser.parse_args()
    from pipeline.mpc import dense

    if args.numba_entry:
        dense._entry = None  # the solvers built from now on have no C entry (solve_qp's plain calls then fall back)
    print("PLDP's entry: " + ("C (pipeline/mpc/_entry.c)" if dense._entry is not None else
                              "numba's dispatcher (--numba-entry, or the C entry is not built: pip install -e . "
                              "with a C compiler)"))
    if args.floor:
        for seq in sequences(args.folder):
            print(f"\n{seq.name}: n = {seq.n}")
            floor(seq)
        return
    results = []
    for seq in sequences(args.folder):
        r = run(seq, args.repeats)
        results.append(r)
        print(f"\n{r['name']}: n = {r['n']}, {r['rows']} rows, {r['qps']} QPs; PLDP first call of a new (Q, A) "
              f"{r['first_call_us']:.0f} us")
        print(f"  {'solver':18s} {'total us':>10s} {'quadprog/x':>11s} {'worst QP':>9s} {'max rel obj err':>16s}")
        for name, s in r["solvers"].items():
            print(f"  {name:18s} {s['total_us']:10.0f} {s['ratio']:11.2f} {s['worst_ratio']:9.2f} "
                  f"{s['max_rel_objective_error']:16.1e}")
    if args.out:
        args.out.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
