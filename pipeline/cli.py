"""The ``blink`` command line. Argument parsing, progress and error messages only: the work is in ``stages/``
and the library.

Bad input (a ValueError from the library, a bad option) prints one line on stderr and exits with code 2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="blink: footstep feasibility in the blink of an eye (Talos), and a PLDP walking-MPC benchmark.",
)

# Steps often have negative coordinates (e.g. a swing foot landing at y < 0); let them through as arguments.
NUMERIC_ARGS = {"ignore_unknown_options": True}


def fail(message: str, code: int = 2) -> None:
    """Print a one-line error and exit (code 2 = bad input)."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def _float_args(values: list[str], names: tuple[str, ...]) -> list[float]:
    if len(values) != len(names):
        fail(f"expected {len(names)} numbers {' '.join(n.upper() for n in names)}, got {len(values)}")
    out = []
    for name, value in zip(names, values):
        try:
            out.append(float(value))
        except ValueError:
            fail(f"{name} must be a number, got {value!r}")
    return out


@app.command(context_settings=NUMERIC_ARGS)
def gait(
    coords: list[str] = typer.Argument(..., metavar="XS YS XE YE", help="Swing (left) sole start and landing, m, in the support (right) sole frame."),
    out: Optional[Path] = typer.Option(None, "--out", help="Save the trajectory to this HDF5 file."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    params_file: Path = typer.Option(Path("params.yaml"), "--params", help="Parameters file ([gait] section)."),
) -> None:
    """Walk one step transition on Talos and print a summary."""
    from pipeline import params as params_mod
    from pipeline.gait import walk_step
    from pipeline.robot import configuration_names, load_robot
    from pipeline.storage import save_trajectory

    step = _float_args(coords, ("xs", "ys", "xe", "ye"))
    try:
        gait_params = params_mod.gait_params(params_file)
        traj = walk_step(step, gait_params)
    except ValueError as exc:
        fail(str(exc))
    summary = traj.summary()
    if out is not None:
        save_trajectory(traj, out, configuration_names(load_robot().model))
        summary["saved_to"] = str(out)
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
        return
    typer.echo(format_gait_summary(summary))


def format_gait_summary(s: dict) -> str:
    """Human-readable lines for a :meth:`StepTrajectory.summary`."""
    lines = [
        f"step (xs, ys, xe, ye) = ({', '.join(f'{v:+.3f}' for v in s['step'])}) m",
        f"duration            {s['duration_s']:.3f} s ({s['ticks']} ticks)",
        f"max ZMP tracking    {s['max_zmp_tracking_error_m'] * 1e3:.3f} mm (cart-table ZMP vs reference)",
        f"max IK residual     {s['max_ik_residual']:.2e} ({'converged' if s['ik_converged'] else 'NOT reached: placement unreachable'}, {s['ik_iterations']} CoM iterations)",
        f"max CoM error       {s['max_com_error_m'] * 1e3:.4f} mm",
        f"max leg overreach   {s['max_overreach_m'] * 1e3:.2f} mm",
        f"final left sole     ({', '.join(f'{v:+.4f}' for v in s['final_left_sole_m'])}) m",
        f"final right sole    ({', '.join(f'{v:+.4f}' for v in s['final_right_sole_m'])}) m",
        f"final CoM           ({', '.join(f'{v:+.4f}' for v in s['final_com_m'])}) m, speed {s['final_com_speed_m_s'] * 1e3:.2f} mm/s",
    ]
    if "saved_to" in s:
        lines.append(f"saved to            {s['saved_to']}")
    return "\n".join(lines)


@app.command()
def run(params_file: Path = typer.Option(Path("params.yaml"), "--params", help="Parameters file.")) -> None:
    """Run the main job on the embedded default: walk the default step, write data/ and reports/."""
    from stages import gait_demo

    try:
        result = gait_demo.run(params_file)
    except ValueError as exc:
        fail(str(exc))
    typer.echo(format_gait_summary(result["summary"]))
    for path in result["outputs"]:
        typer.echo(f"wrote {path}")


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":
    main()
