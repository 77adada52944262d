"""Sample efficiency at equal budgets: F1 on each test set against walked samples, one line per (sampler, model),
from the ``--json`` files of ``benchmarks/bench_models.py``.

    python benchmarks/plot_sample_efficiency.py RUN.json [RUN.json ...] --out reports/sample_efficiency.png
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def f1(row: dict) -> float:
    """F1 from a result row's confusion counts."""
    tp, fp, fn = row["tp"], row["fp"], row["fn"]
    return 2 * tp / (2 * tp + fp + fn) if tp else 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="bench_models --json files")
    ap.add_argument("--out", default="reports/sample_efficiency.png")
    args = ap.parse_args()
    curves: dict[str, dict[str, dict[int, float]]] = defaultdict(lambda: defaultdict(dict))
    for path in args.runs:
        for row in json.loads(Path(path).read_text()):
            value = f1(row) if "tp" in row else row["f1"]  # rows read back from a log carry F1 only
            curves[row["test"]][f"{row['train']} + {row['model']}"][int(row["samples"])] = value
    tests = sorted(curves)
    fig, axes = plt.subplots(1, len(tests), figsize=(6 * len(tests), 4.5), squeeze=False)
    for ax, test in zip(axes[0], tests):
        for label, points in sorted(curves[test].items()):
            n = sorted(points)
            ax.plot(n, [points[k] for k in n], marker="o", label=label)
        ax.set_xscale("log")
        ax.set_xlabel("walked samples")
        ax.set_ylabel("F1 on the fresh test set")
        ax.set_title(f"test set: {test}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
