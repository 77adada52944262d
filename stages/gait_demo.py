"""Stage ``gait``: walk the default step of params.yaml [demo] and report it.

Outputs: data/gait/default_step.h5 (trajectory), reports/gait/summary.json (metrics), reports/gait/default_step.png,
reports/gait/default_step.html (the step in 3-D, ``blink show``'s page).
"""

from __future__ import annotations

import json
from pathlib import Path

from pipeline import params as params_mod
from pipeline.gait.summary import format_gait_summary
from pipeline.gait.trajectory_file import save_trajectory
from pipeline.gait.walk import walk_step
from pipeline.plots import plot_step_trajectory
from pipeline.robot.model import configuration_names, load_robot
from pipeline.viewer.step_page import write_step_page
from stages import main
from stages.walking import robot_and_oracle

TRAJECTORY = Path("data/gait/default_step.h5")
SUMMARY = Path("reports/gait/summary.json")
FIGURE = Path("reports/gait/default_step.png")
PAGE = Path("reports/gait/default_step.html")


def run(params_path: str | Path | None = None, *, robot: str | None = None) -> dict:
    """Walk params [demo].step with params [gait] on params [robot] (or ``robot``); write the trajectory, the
    summary, the figure and the 3-D page (judged with params [oracle])."""
    gait = params_mod.gait_params(params_path)
    robot, oracle = robot_and_oracle(params_path, robot)
    step = params_mod.demo_params(params_path).step
    traj = walk_step(step, gait, robot)
    save_trajectory(traj, TRAJECTORY, configuration_names(load_robot(robot).model))
    summary = traj.summary()
    SUMMARY.parent.mkdir(parents=True, exist_ok=True)
    SUMMARY.write_text(json.dumps(summary, indent=2) + "\n")
    plot_step_trajectory(traj, FIGURE)
    write_step_page(traj, PAGE, oracle, robot)
    return {"summary": summary, "outputs": [TRAJECTORY, SUMMARY, FIGURE, PAGE]}


def describe(result: dict) -> str:
    return format_gait_summary(result["summary"]) + "".join(f"\nwrote {p}" for p in result["outputs"])


if __name__ == "__main__":
    main(run, describe)
