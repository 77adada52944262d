"""The exact leaves' kernel against two other layouts, on one core, on the exact queries of a step model: today's
(8 queries through each tree together), one query through 8 trees at a time with the trees grouped by depth (the C
header's way), and the same with each node's next step and feature packed in one record. Same answers, to the bit.

    python benchmarks/bench_exact_layouts.py [MODEL.npz]     (default: the shipped 4-D release)

docs/results.md (session 9): no layout is faster in numba (3.4-4.2 us per exact query either way). Since session 14
"today's" kernel reads one table of 16-byte nodes with unsigned indices (pipeline.model.ensemble.self_looping).
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.model import release_model  # noqa: E402
from pipeline.model.evaluator import Evaluator, _exact, _predict  # noqa: E402
from pipeline.model.features import N_FEATURES, N_TURNING_FEATURES, features_into  # noqa: E402


@numba.njit(cache=False)
def per_query(points, out, step, feature, threshold, value, roots, order, gdepth, baseline, hip, clip):
    """One query at a time, 8 trees (grouped by depth) descended together; values added in tree order."""
    feats = np.empty(N_FEATURES if points.shape[1] == 4 else N_TURNING_FEATURES)
    vals = np.empty(roots.size)
    node = np.empty(8, dtype=np.int64)
    trees = roots.size
    for k in range(points.shape[0]):
        features_into(points[k], hip, feats)
        for g in range(gdepth.size):
            count = min(8, trees - g * 8)
            for j in range(count):
                node[j] = roots[order[g * 8 + j]]
            for _ in range(gdepth[g]):
                for j in range(count):
                    n = node[j]
                    node[j] = step[n] + (feats[feature[n]] > threshold[n])
            for j in range(count):
                vals[order[g * 8 + j]] = value[node[j]]
        acc = baseline
        for t in range(trees):
            acc += vals[t]
        out[k] = min(clip, max(-clip, acc))


@numba.njit(cache=False)
def per_query_records(points, out, records, threshold, value, roots, order, gdepth, baseline, hip, clip):
    """As ``per_query``, each node's (next step, feature) in one record."""
    feats = np.empty(N_FEATURES if points.shape[1] == 4 else N_TURNING_FEATURES)
    vals = np.empty(roots.size)
    node = np.empty(8, dtype=np.int64)
    trees = roots.size
    for k in range(points.shape[0]):
        features_into(points[k], hip, feats)
        for g in range(gdepth.size):
            count = min(8, trees - g * 8)
            for j in range(count):
                node[j] = roots[order[g * 8 + j]]
            for _ in range(gdepth[g]):
                for j in range(count):
                    n = node[j]
                    node[j] = records[n, 0] + (feats[records[n, 1]] > threshold[n])
            for j in range(count):
                vals[order[g * 8 + j]] = value[node[j]]
        acc = baseline
        for t in range(trees):
            acc += vals[t]
        out[k] = min(clip, max(-clip, acc))


def best_us(fn, points, args, repeats: int = 5) -> tuple[float, np.ndarray]:
    """Best time per query (us) of ``repeats`` calls, and the answers."""
    best, out = np.inf, None
    for _ in range(repeats):
        out = np.full(points.shape[0], np.nan)
        t0 = time.perf_counter()
        fn(points, out, *args)
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / points.shape[0], out


def main() -> None:
    path = sys.argv[1] if len(sys.argv) > 1 else None
    ev = Evaluator.load(path) if path else release_model()
    numba.set_num_threads(1)
    x = ev.lower + (ev.upper - ev.lower) * np.random.default_rng(0).random((400_000, ev.dim))
    gate = np.empty(x.shape[0])
    _predict(x, *ev._batch_args, gate)
    exact = np.ascontiguousarray(x[np.isnan(gate)])
    print(f"{exact.shape[0]} exact queries ({exact.shape[0] / x.shape[0]:.1%} of uniform steps), one core")
    table, value, roots, depth, baseline, hip, clip = ev._exact_args
    step, feature = table["step"].astype(np.int64), table["feature"].astype(np.int64)  # the session-9 layouts
    threshold = np.ascontiguousarray(table["threshold"])
    order = np.argsort(-depth, kind="stable").astype(np.int64)
    gdepth = np.array([depth[order[g * 8:(g + 1) * 8]].max() for g in range((roots.size + 7) // 8)], dtype=np.int64)
    records = np.column_stack([step, feature]).astype(np.int32)
    layouts = {"today (8 queries per tree)": (_exact, ev._exact_args),
               "8 trees per query, by depth": (per_query, (step, feature, threshold, value, roots, order, gdepth,
                                                            baseline, hip, clip)),
               "the same, packed records": (per_query_records, (records, threshold, value, roots, order, gdepth,
                                                                 baseline, hip, clip))}
    for fn, args in layouts.values():  # compile
        fn(exact[:10], np.full(10, np.nan), *args)
    for _ in range(2):
        times = {name: best_us(fn, exact, args) for name, (fn, args) in layouts.items()}
        base, answers = times["today (8 queries per tree)"]
        print("; ".join(f"{name} {t:.2f} us ({base / t:.2f}x, same answers {np.array_equal(out, answers)})"
                        for name, (t, out) in times.items()))


if __name__ == "__main__":
    main()
