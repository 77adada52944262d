"""Human-readable text of a step trajectory's summary (``blink gait`` and the ``gait`` stage)."""

from __future__ import annotations


def format_gait_summary(s: dict) -> str:
    """Human-readable lines for a :meth:`pipeline.gait.walk.StepTrajectory.summary` dict."""
    fields = "xs, ys, xe, ye" if len(s["step"]) == 4 else "xs, ys, ths, xe, ye, the"
    units = "m" if len(s["step"]) == 4 else "m, rad"
    lines = [
        f"step ({fields}) = ({', '.join(f'{v:+.3f}' for v in s['step'])}) {units}",
        f"duration            {s['duration_s']:.3f} s ({s['ticks']} ticks)",
        f"max ZMP tracking    {s['max_zmp_tracking_error_m'] * 1e3:.3f} mm (cart-table ZMP vs reference)",
        f"max IK residual     {s['max_ik_residual']:.2e} "
        f"({'converged' if s['ik_converged'] else 'NOT reached: placement unreachable'}, "
        f"{s['ik_iterations']} CoM iterations)",
        f"max CoM error       {s['max_com_error_m'] * 1e3:.4f} mm",
        f"max leg overreach   {s['max_overreach_m'] * 1e3:.2f} mm",
        f"final left sole     ({', '.join(f'{v:+.4f}' for v in s['final_left_sole_m'])}) m",
        *([f"final left yaw      {s['final_left_sole_yaw_planned_rad']:+.4f} rad planned, sole orientation error "
           f"at most {s['max_sole_orientation_error_rad']:.1e} rad"] if "final_left_sole_yaw_planned_rad" in s else []),
        f"final right sole    ({', '.join(f'{v:+.4f}' for v in s['final_right_sole_m'])}) m",
        f"final CoM           ({', '.join(f'{v:+.4f}' for v in s['final_com_m'])}) m, speed "
        f"{s['final_com_speed_m_s'] * 1e3:.2f} mm/s",
    ]
    if "saved_to" in s:
        lines.append(f"saved to            {s['saved_to']}")
    return "\n".join(lines)
