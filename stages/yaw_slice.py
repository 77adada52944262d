"""Stage ``yaw_slice``: f of turning steps (#15) over landings (x_e, y_e) at a few landing yaws, and over
(x_e, theta_e); the picture of what a turn costs.

Outputs data/yaw_slice.h5 (grids, f, limiting term) and reports/yaw_slice.png.

    python -m stages.yaw_slice [params.yaml]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.oracle.parallel import evaluate_parallel
from pipeline.oracle.slice_file import YawSlice, write_yaw_slice
from pipeline.params import TERM_NAMES
from pipeline.plots import plot_yaw_slice
from pipeline.progress import console
from stages import main
from stages.f_slice import slice_inputs

DATA = Path("data/yaw_slice.h5")
FIGURE = Path("reports/yaw_slice.png")


def run(params_path: str | Path | None = None, *, robot: str | None = None) -> dict:
    """Evaluate the turning grids of params [slice] with [gait] [oracle] and [sample].jobs; write data and figure."""
    cfg, gait, oracle, jobs, robot = slice_inputs(params_path, robot)
    nx, ny = cfg.resolution
    x_e, y_e = np.linspace(*cfg.x_e, nx), np.linspace(*cfg.y_e, ny)
    yaws = np.linspace(*cfg.yaw_range, cfg.yaw_resolution)
    landing_yaws = np.asarray(cfg.landing_yaws)
    gx, gy = np.meshgrid(x_e, y_e)
    grids = [np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, yaw)]) for yaw in landing_yaws]
    tx, tyaw = np.meshgrid(x_e, yaws)
    grids.append(np.column_stack([tx.ravel(), np.full(tx.size, cfg.yaw_landing_y), tyaw.ravel()]))
    landings = np.concatenate(grids)  # (x_e, y_e, theta_e)
    start = np.array([*cfg.start, 0.0])
    steps = np.column_stack([np.broadcast_to(start, (landings.shape[0], 3)), landings])
    with console.status(f"yaw slice: {steps.shape[0]} turning steps on {jobs} workers"):
        batch = evaluate_parallel(steps, gait, oracle, jobs=jobs, robot=robot)
    k, cut = landing_yaws.size, landing_yaws.size * gx.size
    result = YawSlice(start=start, x_e=x_e, y_e=y_e, landing_yaws=landing_yaws,
                      f=batch.f[:cut].reshape(k, ny, nx), limiting=batch.limiting[:cut].reshape(k, ny, nx),
                      yaw_landing_y=cfg.yaw_landing_y, yaws=yaws, yaw_f=batch.f[cut:].reshape(yaws.size, nx),
                      yaw_limiting=batch.limiting[cut:].reshape(yaws.size, nx))
    write_yaw_slice(DATA, result)
    plot_yaw_slice(result, TERM_NAMES, oracle, FIGURE)
    shares = {f"{yaw:+.2f}": float(np.mean(result.f[i] > 0)) for i, yaw in enumerate(landing_yaws)}
    return {"feasible_share": shares, "steps": int(steps.shape[0]), "outputs": [DATA, FIGURE]}


def describe(result: dict) -> str:
    shares = ", ".join(f"{yaw} rad {share:.1%}" for yaw, share in result["feasible_share"].items())
    return f"yaw slice: {result['steps']} turning steps; landings feasible at theta_e = {shares}"


if __name__ == "__main__":
    main(run, describe)
