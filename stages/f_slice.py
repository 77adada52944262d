"""Stage ``f_slice``: f over a grid of landing positions (x_e, y_e) for a fixed swing start; a picture to believe.

Outputs data/f_slice.h5 (grid, f, terms, limiting term) and reports/f_slice.png.

    python -m stages.f_slice [params.yaml]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline import params as params_mod
from pipeline.oracle.parallel import evaluate_parallel
from pipeline.oracle.slice_file import FSlice, write_f_slice
from pipeline.params import TERM_NAMES
from pipeline.plots import plot_f_slice
from pipeline.progress import console
from stages import main
from stages.walking import robot_and_oracle

DATA = Path("data/f_slice.h5")
FIGURE = Path("reports/f_slice.png")


def slice_inputs(params_path: str | Path | None = None, robot: str | None = None) -> tuple:
    """(params [slice], [gait], [oracle], [sample].jobs, robot): what the slice stages read (the oracle with the
    robot's sole patch, the robot from params [robot] unless ``robot``)."""
    robot, oracle = robot_and_oracle(params_path, robot)
    return (params_mod.slice_params(params_path), params_mod.gait_params(params_path), oracle,
            params_mod.sample_params(params_path).jobs, robot)


def run(params_path: str | Path | None = None, *, robot: str | None = None) -> dict:
    """Evaluate the grid of params [slice] with params [gait] [oracle] and [sample].jobs; write data and figure."""
    cfg, gait, oracle, jobs, robot = slice_inputs(params_path, robot)
    nx, ny = cfg.resolution
    x_e = np.linspace(*cfg.x_e, nx)
    y_e = np.linspace(*cfg.y_e, ny)
    gx, gy = np.meshgrid(x_e, y_e)
    steps = np.column_stack([np.full(gx.size, cfg.start[0]), np.full(gx.size, cfg.start[1]), gx.ravel(), gy.ravel()])
    with console.status(f"f slice: {steps.shape[0]} steps on {jobs} workers"):
        batch = evaluate_parallel(steps, gait, oracle, jobs=jobs, robot=robot)
    f = batch.f.reshape(ny, nx)
    limiting = batch.limiting.reshape(ny, nx)
    write_f_slice(DATA, FSlice(np.asarray(cfg.start), x_e, y_e, f, limiting, batch.terms.reshape(ny, nx, -1)))
    plot_f_slice(x_e, y_e, f, limiting, cfg.start, TERM_NAMES, oracle, FIGURE)
    return {"feasible_share": float(np.mean(f > 0)), "steps": int(f.size), "outputs": [DATA, FIGURE]}


def describe(result: dict) -> str:
    return f"f slice: {result['steps']} steps, {result['feasible_share']:.1%} feasible"


if __name__ == "__main__":
    main(run, describe)
