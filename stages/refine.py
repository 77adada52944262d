"""Stage ``refine``: grow the box tree from data/samples.h5 with the real oracle into data/tree.h5 (resumable).

Also draws reports/tree_slice.png: the leaves cutting the slice (x_s, y_s) = params [slice].start and the samples
near it, like the paper's Fig. 2 and 3.

    python -m stages.refine [params.yaml]
"""

from __future__ import annotations

from pathlib import Path

from pipeline import params as params_mod
from pipeline.plots import plot_tree_slice
from pipeline.progress import tree_progress
from pipeline.sampling.refinement import RefineSummary, run_refinement
from pipeline.sampling.tree_file import read_tree
from pipeline.validation import TURNING_YAW_COLUMNS
from stages import main
from stages.walking import robot_and_oracle

FIGURE = Path("reports/tree_slice.png")


def run(params_path: str | Path | None = None, *, backend: str = "loky", scheduler: str | None = None,
        jobs: int | None = None, robot: str | None = None, replace_stale: bool = False,
        **overrides) -> RefineSummary:
    """Read params [robot] [refine] [gait] [oracle] [sample].jobs, refine, draw the slice figure; return the summary.
    ``replace_stale``: a tree or journal of other settings is set aside instead of refused (``dvc repro``)."""
    cfg = params_mod.refine_params(params_path, **overrides)
    gait = params_mod.gait_params(params_path)
    robot, oracle = robot_and_oracle(params_path, robot)
    jobs = jobs or params_mod.sample_params(params_path).jobs
    summary = run_refinement(cfg, gait, oracle, jobs=jobs, robot=robot, backend=backend, scheduler=scheduler,
                             progress=lambda total, already: tree_progress("refining f", total),
                             replace_stale=replace_stale)
    draw_slice(summary.path, params_mod.slice_params(params_path).start)
    return summary


def draw_slice(tree_path: Path, start) -> Path:
    """reports/tree_slice.png from a tree file: the landings (x_e, y_e) of the swing start ``start``; for a tree of
    turning steps, without yaw (theta_s = theta_e = 0)."""
    _, nodes, samples = read_tree(tree_path)
    width = 0.25 * (nodes.upper[0] - nodes.lower[0])[:2].min()
    fixed = {0: float(start[0]), 1: float(start[1])}
    dims, turning = (2, 3), ""
    if nodes.lower.shape[1] == 6:  # x_s, y_s, theta_s, x_e, y_e, theta_e
        dims, turning = (3, 4), f" and both yaws within {width:.2f} rad of 0"
        fixed |= dict.fromkeys(TURNING_YAW_COLUMNS, 0.0)
    return plot_tree_slice(nodes.lower, nodes.upper, nodes.leaves, samples["x"], samples["f"], dims, fixed, width,
                           ("x_e [m]", "y_e [m]"),
                           f"real f: leaves cutting (x_s, y_s) = ({start[0]:+.2f}, {start[1]:+.2f}); samples with "
                           f"x_s, y_s within {width:.2f} m of it{turning}", FIGURE)


def describe(s: RefineSummary) -> str:
    if s.evaluated == 0 and s.resumed_rounds == 0:
        return f"{s.path}: {s.total} samples, {s.message}"
    return (f"{s.path}: {s.total} samples ({s.initial} uniform + {s.total - s.initial} from the tree; {s.evaluated} "
            f"evaluated now, {s.resumed_rounds} rounds resumed); {s.leaves} leaves, {s.frontier} frontier; "
            f"feasible {s.feasible / s.total:.1%}, errors {s.errors}; {s.seconds:.1f} s, {s.rate:.1f} samples/s"
            + (f"; {s.message}" if s.message else ""))


if __name__ == "__main__":
    main(run, describe)
