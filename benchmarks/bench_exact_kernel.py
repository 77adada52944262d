"""The evaluator's kernels against the previous ones (before 429f90c, kept here), on the same steps in one run, one
core (and the batch on every core too): the exact leaves (boosted trees, now 8 queries at a time through each tree
with branch-free fixed-depth descents; before one query at a time, a branch per level) on the steps that fall in
them; the whole batch (now also 8 queries at a time through the gate, constant leaves answered from the node table;
before one at a time, every leaf read from a 15-coefficient row); the single query (now packed tables and no
conversion of a float64 array; before 12 arrays per call).

    python benchmarks/bench_exact_kernel.py --model models/talos_step.npz [--steps TEST.h5]
"""

from __future__ import annotations

import argparse
import time

import numba  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.model import evaluator as evaluator_mod  # noqa: E402
from pipeline.model.ensemble import decision_one  # noqa: E402
from pipeline.model.evaluator import Evaluator  # noqa: E402
from pipeline.model.features import N_FEATURES, features_into  # noqa: E402
from pipeline.sampling.samples_file import read_samples  # noqa: E402


@numba.njit(cache=True)
def previous_exact(points, out, ens_feature, ens_threshold, ens_left, ens_right, ens_value, ens_roots, baseline,
                   hip_offset, clip):  # pragma: no cover - compiled
    """The kernel before the blocked descent (429f90c^), kept here as the baseline."""
    features = np.empty(N_FEATURES)
    for k in range(points.shape[0]):
        if out[k] != out[k]:
            features_into(points[k], hip_offset, features)
            v = decision_one(features, ens_feature, ens_threshold, ens_left, ens_right, ens_value, ens_roots,
                             baseline)
            out[k] = min(clip, max(-clip, v))


@numba.njit(cache=True)
def previous_predict(
    points, lower, upper, split_dim, split_value, children, leaf_row, center, inv_hw, coef, leaf_exact, out
):  # pragma: no cover
    """f_hat of the polynomial leaves into out; NaN where the leaf is exact (``_exact`` fills those); returns the
    number of non-finite queries. Two kernels rather than one: a call's cost grows with its array arguments, and a
    single query in a certain box should not pay for the classifier's seven arrays."""
    n, d = points.shape
    u = np.empty(d)
    bad = 0
    for k in range(n):
        inside = True
        for i in range(d):
            v = points[k, i]
            if not np.isfinite(v):
                bad += 1
                inside = False
                break
            if not (lower[i] <= v <= upper[i]):
                inside = False
        if not inside:
            out[k] = -np.inf
            continue
        node = 0
        while children[node, 0] >= 0:
            if points[k, split_dim[node]] >= split_value[node]:
                node = children[node, 1]
            else:
                node = children[node, 0]
        row = leaf_row[node]
        if leaf_exact[row]:
            out[k] = np.nan
            continue
        for i in range(d):
            u[i] = (points[k, i] - center[row, i]) * inv_hw[row, i]
        c = coef[row]
        acc = c[0]
        p = 1
        for i in range(d):
            acc += c[p] * u[i]
            p += 1
        for i in range(d):
            for j in range(i, d):
                acc += c[p] * u[i] * u[j]
                p += 1
        out[k] = acc
    return bad


def previous_single(ev: Evaluator, old_gate: tuple, old_exact: tuple, x) -> float:
    """``Evaluator.predict`` of one step before 429f90c (conversion, reshape, the 12-array kernel)."""
    arr = np.asarray(x, dtype=np.float64).reshape(1, -1)
    if arr.shape[1] != ev.dim:
        raise ValueError("bad width")
    out = np.empty(1)
    if previous_predict(arr, *old_gate, out):
        raise ValueError("queries must be finite numbers")
    if out[0] != out[0]:
        previous_exact(arr, out, *old_exact)
    return float(out[0])


def median_single(fn, steps: np.ndarray, count: int = 20000) -> float:
    times = np.empty(count)
    for i in range(count):
        q = steps[i % steps.shape[0]]
        t0 = time.perf_counter()
        fn(q)
        times[i] = time.perf_counter() - t0
    return 1e6 * float(np.median(times))


def best_of(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="models/talos_step.npz")
    ap.add_argument("--steps", default=None, help="a samples file whose steps are queried too")
    args = ap.parse_args()
    cores = numba.config.NUMBA_NUM_THREADS
    numba.set_num_threads(1)
    ev = Evaluator.load(args.model)
    a, h = ev.arrays(), ev.header
    old_args = (*(a[k] for k in ("ens_feature", "ens_threshold", "ens_left", "ens_right", "ens_value", "ens_roots")),
                float(h["ensemble_baseline"]), float(h["hip_offset"]), float(h["clip"]))
    old_gate = tuple(a[k] for k in ("lower", "upper", "split_dim", "split_value", "children", "leaf_row", "center",
                                    "inv_half_width", "coef", "leaf_exact"))
    sets = {"uniform": ev.lower + (ev.upper - ev.lower) * np.random.default_rng(0).random((1_000_000, ev.dim))}
    if args.steps:
        sets["test file"] = read_samples(args.steps)[1]["x"]
    for name, steps in sets.items():
        gate = np.empty(steps.shape[0])
        evaluator_mod._predict(steps, *ev._batch_args, gate)
        exact = np.isnan(gate)
        pts = np.ascontiguousarray(steps[exact])
        ours, theirs = gate[exact].copy(), gate[exact].copy()
        evaluator_mod._exact(pts, ours, *ev._exact_args)
        previous_exact(pts, theirs, *old_args)
        assert np.array_equal(ours, theirs), "the two kernels disagree"
        t_new = best_of(lambda p=pts: evaluator_mod._exact(p, np.full(p.shape[0], np.nan), *ev._exact_args))
        t_old = best_of(lambda p=pts: previous_exact(p, np.full(p.shape[0], np.nan), *old_args))
        t_all = best_of(lambda s=steps: ev.predict(s))
        numba.set_num_threads(cores)
        t_cores = best_of(lambda s=steps: ev.predict(s))
        numba.set_num_threads(1)

        def before(s=steps):
            out = np.empty(s.shape[0])
            previous_predict(s, *old_gate, out)
            previous_exact(s, out, *old_args)

        t_before = best_of(before)
        print(f"{name:9s}: {pts.shape[0]} of {steps.shape[0]} steps in exact leaves; per exact step "
              f"{1e6 * t_old / pts.shape[0]:.2f} us before, {1e6 * t_new / pts.shape[0]:.2f} us now "
              f"({t_old / t_new:.2f}x); whole batch before {steps.shape[0] / t_before / 1e6:.2f} M steps/s, now "
              f"{steps.shape[0] / t_all / 1e6:.2f} M steps/s ({t_before / t_all:.2f}x) on one core, "
              f"{steps.shape[0] / t_cores / 1e6:.2f} M steps/s on {cores} cores", flush=True)
        singles = steps[:20000]
        assert all(previous_single(ev, old_gate, old_args, q) == ev.predict(q) for q in singles[:2000])
        new_us = median_single(ev.predict, singles)
        old_us = median_single(lambda q: previous_single(ev, old_gate, old_args, q), singles)
        print(f"{name:9s}: single query (median of 20 000) {old_us:.2f} us before, {new_us:.2f} us now "
              f"({old_us / new_us:.2f}x)", flush=True)


if __name__ == "__main__":
    main()
