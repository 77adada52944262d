"""A footstep plan as a report: ``plan.json`` (every step, its model value and, if checked, its true f) and
``plan.png`` (top view)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pipeline.fileio import json_safe
from pipeline.planner.astar import Plan, PlannerParams
from pipeline.plots import plot_footstep_plan


def _transition_names(dim: int) -> tuple[str, ...]:
    """The names of a transition's coordinates in the model's frame: 4 (x_s, y_s, x_e, y_e) or 6 (with yaws)."""
    return ("x_s", "y_s", "x_e", "y_e") if dim == 4 else ("x_s", "y_s", "theta_s", "x_e", "y_e", "theta_e")


def check_plan(plan: Plan, gait=None, oracle=None) -> np.ndarray:
    """(s,) the true f of every planned step (the real oracle walks each one; ~13 ms a step)."""
    from pipeline.oracle.feasibility import evaluate

    return evaluate(plan.steps, gait, oracle).f if len(plan.steps) else np.zeros(0)


def write_plan_report(plan: Plan, folder: str | Path, params: PlannerParams | None = None,
                      true_f: np.ndarray | None = None, walk=None) -> dict[str, Path]:
    """Write ``folder/plan.json`` and ``folder/plan.png`` (with the walk's CoM and ZMP if a
    :class:`pipeline.planner.walk.PlannedWalk` is given); returns their paths."""
    prm = params or PlannerParams()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    names = ("left", "right")
    steps = [{"index": i + 1, "foot": names[int(s)], "landing_m": plan.feet[i + 1][int(s)].tolist(),
              **({} if plan.yaw is None else {"landing_yaw_rad": float(plan.yaw[i + 1][int(s)])}),
              "transition": dict(zip(_transition_names(plan.steps.shape[1]), plan.steps[i].tolist())),
              "f_hat": float(plan.f_hat[i]), **({} if true_f is None else {"f": float(true_f[i])})}
             for i, s in enumerate(plan.swing)]
    doc = {"reached": plan.reached, "reason": plan.reason, "goal_m": list(plan.goal), "goal_yaw_rad": plan.goal_yaw,
           "start_feet_m": plan.feet[0].tolist(), "obstacles_m": [vars(o) for o in plan.obstacles],
           "steps": steps, "expansions": plan.expansions, "transition_checks": plan.checks,
           "seconds": plan.seconds, "checks_per_second": plan.checks_per_second,
           "all_true_f_positive": None if true_f is None else bool(np.all(true_f > 0)),
           "walk": None if walk is None else {
               "samples": int(walk.time.size), "zmp_inside_every_sample": walk.zmp_inside,
               "max_zmp_excess_m": float(walk.zmp_excess.max()), "max_pldp_iterations": int(walk.iterations.max()),
               "final_com_m": walk.com[-1].tolist()}}
    json_path = folder / "plan.json"
    json_path.write_text(json.dumps(json_safe(doc), indent=2) + "\n")
    obstacles = np.array([[o.xmin, o.ymin, o.xmax, o.ymax] for o in plan.obstacles]).reshape(-1, 4)
    title = (f"{len(plan.swing)} steps to ({plan.goal[0]:g}, {plan.goal[1]:g})" if plan.reached
             else f"no plan: {plan.reason} (closest state shown)")
    png = plot_footstep_plan(plan.feet, plan.swing, obstacles, plan.goal, prm.sole_x, prm.sole_y, title,
                             folder / "plan.png", None if walk is None else walk.com,
                             None if walk is None else walk.zmp, yaw=plan.yaw)
    return {"json": json_path, "png": png}


def write_correction_report(correction, folder: str | Path, true_f: np.ndarray, walk, times: np.ndarray,
                            velocity: np.ndarray, params: PlannerParams | None = None) -> dict[str, Path]:
    """``folder/correct.json`` (every step: the hand's velocity, desired and executed landing, corrected or not,
    decision time, the time its swing start took to prepare, f_hat, true f; the walk's ZMP check) and
    ``folder/correct.png`` (desired vs executed footprints, CoM and ZMP)."""
    prm = params or PlannerParams()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    c, names = correction, ("left", "right")
    turning = c.plan.yaw is not None
    steps = [{"index": i + 1, "time_s": float(times[i]), "hand_velocity_m_s": velocity[i][:2].tolist(),
              "hand_yaw_rate_rad_s": float(velocity[i][2]) if len(velocity[i]) > 2 else 0.0,
              "foot": names[int(s)], "desired_m": c.desired[i].tolist(), "executed_m": c.executed[i].tolist(),
              **({"desired_yaw_rad": float(c.desired_yaw[i]), "executed_yaw_rad": float(c.executed_yaw[i])}
                 if turning else {}),
              "corrected": bool(c.corrected[i]), "decision_us": float(c.decision_us[i]),
              "prepare_us": float(c.prepare_us[i]), "model_queries": int(c.queries[i]),
              "f_hat": float(c.plan.f_hat[i]), "f": float(true_f[i])}
             for i, s in enumerate(c.plan.swing)]
    doc = {"steps": steps, "corrected": int(c.corrected.sum()),
           "decision_us": {"mean": float(c.decision_us.mean()), "max": float(c.decision_us.max())},
           "prepare_us": {"mean": float(c.prepare_us.mean()), "max": float(c.prepare_us.max())},
           "all_true_f_positive": bool(np.all(true_f > 0)),
           "walk": {"samples": int(walk.time.size), "zmp_inside_every_sample": walk.zmp_inside,
                    "max_zmp_excess_m": float(walk.zmp_excess.max())}}
    json_path = folder / "correct.json"
    json_path.write_text(json.dumps(json_safe(doc), indent=2) + "\n")
    title = (f"hand-guided walk: {len(steps)} steps, {doc['corrected']} corrected by the model, "
             f"min true f {true_f.min():+.3f}")
    png = plot_footstep_plan(c.plan.feet, c.plan.swing, np.zeros((0, 4)), c.plan.goal, prm.sole_x, prm.sole_y,
                             title, folder / "correct.png", walk.com, walk.zmp, desired=c.desired, yaw=c.plan.yaw,
                             desired_yaw=c.desired_yaw if turning else None)
    return {"json": json_path, "png": png}
