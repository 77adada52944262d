"""Stage ``bench_mpc``: every recorded QP with every solver, in one run; closed-loop walks with PLDP (at each
iteration limit of [mpc].drift_iterations) in the loop against the exact walk -> reports/mpc/ (summary.json,
summary.md, per walk fig5_time_per_qp_<walk>.png, fig6_active_<walk>.png on the replayed QPs,
fig6_closed_loop_<walk>.png in the loop).

    python -m stages.bench_mpc [params.yaml]
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline import params as params_mod
from pipeline.fileio import check_writable, json_safe
from pipeline.mpc.bench import (
    closed_loop_drift,
    fixed_work_times,
    quality,
    reference,
    run_solver,
    solver_functions,
    summarize,
    warm_up,
)
from pipeline.mpc.walks import read_walk
from pipeline.plots import plot_active_difference, plot_time_per_qp
from pipeline.progress import console
from stages import main
from stages.record_walks import WALKS

OUT = Path("reports/mpc")


@dataclass(frozen=True)
class BenchReport:
    """What the stage measured (``results``: per walk, as in summary.json) and where it wrote the report."""

    results: dict
    out: Path


def run(params_path: str | Path | None = None, walks: list[Path] | None = None,
        out: Path | None = None) -> BenchReport:
    """Benchmark on one core: the process is pinned to one CPU (fewer migrations, less jitter) and BLAS and
    OpenMP pools are limited to one thread for every solver (idle worker threads of one solver's library
    otherwise spin and slow down the next one)."""
    import os

    from threadpoolctl import threadpool_limits

    cfg = params_mod.mpc_params(params_path)
    repeats, drift_iterations = cfg.bench_repeats, list(cfg.drift_iterations)

    affinity = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    try:
        if affinity:
            os.sched_setaffinity(0, {max(affinity)})
        with threadpool_limits(1):
            out = Path(out or OUT)
            return BenchReport(_run(walks, out, repeats, drift_iterations), out)
    finally:
        if affinity:
            os.sched_setaffinity(0, affinity)


def _run(walks: list[Path] | None, out: Path, repeats: int, drift_iterations: list[int]) -> dict:
    paths = [Path(p) for p in walks] if walks else sorted(WALKS.glob("*.h5"))
    if not paths:
        raise ValueError("no walk files (run `blink record-walks` or pass --walks)")
    check_writable(out)  # before minutes of timing, not after
    results: dict[str, dict] = {}
    for path in paths:
        walk = read_walk(path)
        warm_up(walk.Q, walk.G)
        ref_u, ref_obj = reference(walk)
        per_solver, times, diffs = {}, {}, {}
        with console.status(f"benchmarking {walk.name} ({walk.K} QPs)"):
            for name, fn in solver_functions(walk).items():
                run_ = run_solver(name, fn, walk.K, repeats)
                q = quality(walk, run_, ref_u, ref_obj)
                times[name] = run_.times
                best = summarize(run_.best_times) if run_.best_times is not None else {}
                per_solver[name] = {**summarize(run_.times), **{f"best_of_{repeats}_{k}": v for k, v in best.items()},
                                    "max_objective_gap": float(q.gap.max()),
                                    "max_violation": float(q.violation.max()),
                                    "active_diff_min": int(q.active_diff.min()),
                                    "active_diff_max": int(q.active_diff.max()),
                                    "active_diff_mean": float(q.active_diff.mean())}
                active_exact = q.active_exact  # the exact active set: the same for every solver
                diffs[name] = q.active_diff
            jitter = summarize(fixed_work_times(walk, walk.K))
            drifts = [d for d in (closed_loop_drift(walk, it) for it in drift_iterations) if d is not None]
        base = per_solver["quadprog"]["mean_us"]
        for s in per_solver.values():
            s["speedup_vs_quadprog_mean"] = base / s["mean_us"]
        final_support = None
        if walk.state is not None and walk.zmp is not None:
            final_support = float(np.linalg.norm(walk.state[-1, 0, :] - walk.zmp[-1]))
        results[walk.name] = {"qps": walk.K, "n": walk.n, "m": walk.m, "solvers": per_solver,
                              "exact_walk_final_com_to_zmp_m": final_support,
                              "active_exact_mean": float(active_exact.mean()),
                              "active_exact_max": int(active_exact.max()), "fixed_work_timing": jitter,
                              "closed_loop_pldp": [d.summary() for d in drifts]}
        plot_time_per_qp(times, walk.name, out / f"fig5_time_per_qp_{walk.name}.png")
        plot_active_difference(active_exact, diffs, walk.name, out / f"fig6_active_{walk.name}.png")
        if drifts:
            plot_active_difference(drifts[0].active_exact, {f"pldp_warm_{d.max_iter}it": d.active_diff for d in drifts},
                                   f"{walk.name} closed loop", out / f"fig6_closed_loop_{walk.name}.png")
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(json_safe(results), indent=2) + "\n")
    (out / "summary.md").write_text(markdown(results))
    return results


def markdown(results: dict) -> str:
    lines = ["# Walking-MPC QP benchmark", "",
             "Times per QP in microseconds, one run on one machine, single pass (best-of-repeats: every QP re-solved "
             "from the same solver state, fastest kept); speed-up = quadprog mean / solver mean; gap = "
             "largest relative objective gap to the exact solution; violation = largest constraint violation; "
             "active = active constraints minus the exact active set (min..max).", ""]
    for walk, r in results.items():
        lines += [
            f"## {walk}: {r['qps']} QPs, n = {r['n']}, m = {r['m']} double-sided, exact active set "
            f"{r['active_exact_mean']:.1f} on average (max {r['active_exact_max']})",
            "",
            "| solver | mean | median | p99 | max | best-of-repeats p99 / max | speed-up | gap | violation | active |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for name, s in r["solvers"].items():
            rep = next((k[: -len("_p99_us")] for k in s if k.startswith("best_of_") and k.endswith("_p99_us")), None)
            best = f"{s[rep + '_p99_us']:.1f} / {s[rep + '_max_us']:.1f}" if rep else "n/a"
            lines.append(
                f"| {name} | {s['mean_us']:.1f} | {s['median_us']:.1f} | {s['p99_us']:.1f} | {s['max_us']:.1f} | "
                f"{best} | "
                f"{s['speedup_vs_quadprog_mean']:.1f}x | {s['max_objective_gap']:.1e} | {s['max_violation']:.1e} | "
                f"{s['active_diff_min']}..{s['active_diff_max']} |"
            )
        if r.get("exact_walk_final_com_to_zmp_m") is not None and r["exact_walk_final_com_to_zmp_m"] > 0.1:
            lines += [
                "",
                f"The exact walk does not recover: its CoM ends {r['exact_walk_final_com_to_zmp_m']:.2f} m from its "
                "ZMP "
                "(a push too strong for fixed footsteps).",
            ]
        j = r["fixed_work_timing"]
        lines += ["", f"Machine jitter in this run: one fixed QP (PLDP cold on QP 0) timed {r['qps']} times: median "
                  f"{j['median_us']:.1f}, p99 {j['p99_us']:.1f}, max {j['max_us']:.1f} us."]
        if r["closed_loop_pldp"]:
            lines += [
                "",
                "Closed loop with PLDP (warm, no removal) in the loop against the exact walk, per iteration limit:",
                "",
                "| iterations | max CoM distance mm | final CoM distance mm | max ZMP distance mm | p95 ZMP mm | "
                "mean ZMP mm | active - exact (min..max) |",
                "|---|---|---|---|---|---|---|",
            ]
            lines += [
                f"| {d['max_iter']} | {1e3 * d['max_com_m']:.2f} | {1e3 * d['final_com_m']:.2f} | "
                f"{1e3 * d['max_zmp_m']:.2f} | "
                f"{1e3 * d['p95_zmp_m']:.2f} | {1e3 * d['mean_zmp_m']:.2f} | "
                f"{d['active_diff_min']}..{d['active_diff_max']} |"
                for d in r["closed_loop_pldp"]
            ]
        lines.append("")
    return "\n".join(lines)


def describe(report: BenchReport) -> str:
    rows = []
    for walk, r in report.results.items():
        s = r["solvers"]
        line = (f"{walk}: quadprog {s['quadprog']['mean_us']:.0f} us; PLDP cold "
                f"{s['pldp_cold']['speedup_vs_quadprog_mean']:.1f}x")
        if "pldp_warm_2it" in s:  # walks of the LMPC only (QPs from elsewhere go through the general entry)
            line += (f", warm 2 it {s['pldp_warm_2it']['speedup_vs_quadprog_mean']:.1f}x (max "
                     f"{s['pldp_warm_2it']['max_us']:.0f} us)")
        if r["closed_loop_pldp"]:
            d = r["closed_loop_pldp"][0]
            line += (f"; closed loop ({d['max_iter']} it): CoM {1e3 * d['max_com_m']:.1f} mm, "
                     f"ZMP {1e3 * d['max_zmp_m']:.1f} mm from the exact walk")
        rows.append(line)
    return "\n".join(rows) + f"\nwrote {report.out / 'summary.md'}"


if __name__ == "__main__":
    main(run, describe)
