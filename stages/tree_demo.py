"""Stage ``tree_demo``: the box tree on an analytic 2-D function (thin curved shell): reports/tree_analytic.png.

    python -m stages.tree_demo [params.yaml]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline import params as params_mod
from pipeline.plots import plot_tree_slice
from pipeline.sampling import analytic
from pipeline.sampling.tree import refine
from stages import main

FIGURE = Path("reports/tree_analytic.png")


def run(params_path: str | Path | None = None) -> dict:
    """Refine the 2-D thin shell with params [refine] (rho_boost, seed, batch) and 3000 samples; draw it."""
    cfg = params_mod.refine_params(params_path)
    f = analytic.thin_shell(2)
    tree = refine(f, np.zeros(2), np.ones(2), 3000, rho_boost=cfg.rho_boost, batch=cfg.batch, seed=cfg.seed)
    nodes = tree.node_arrays()
    plot_tree_slice(nodes.lower, nodes.upper, tree.leaves(), tree.X, tree.y, (0, 1), {}, 0.0, ("u_0", "u_1"),
                    f"thin shell, 3000 samples, rho_boost {cfg.rho_boost}: {len(tree.frontier_leaves())} frontier and "
                    f"{len(tree.regular_leaves())} regular leaves", FIGURE)
    return {"outputs": [FIGURE]}


def describe(result: dict) -> str:
    return "".join(f"wrote {p}" for p in result["outputs"])


if __name__ == "__main__":
    main(run, describe)
