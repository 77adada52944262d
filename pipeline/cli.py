"""The ``blink`` command line. Argument parsing, progress and error messages only: the work is in ``stages/``
and the library.

Bad input (a ValueError from the library, a bad option) prints one line on stderr and exits with code 2.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import typer

app = typer.Typer(
    add_completion=False,
    rich_markup_mode=None,  # help strings name params sections in brackets ([gait]): print them as written
    no_args_is_help=True,
    help="blink: footstep feasibility in the blink of an eye (Talos), and a PLDP walking-MPC benchmark.",
)


@app.callback()
def _before_a_command() -> None:
    """Runs before any command (not for ``blink`` or ``blink --help`` alone, which need no numba)."""
    from pipeline.progress import announce_compilation

    announce_compilation()


# Steps often have negative coordinates (e.g. a swing foot landing at y < 0); let them through as arguments.
NUMERIC_ARGS = {"ignore_unknown_options": True}
PARAMS_DEFAULT = "default: ./params.yaml if present, else the built-in defaults"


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


STEP_NAMES = ("xs", "ys", "xe", "ye")
TURNING_STEP_NAMES = ("xs", "ys", "ths", "xe", "ye", "the")
STEP_METAVAR = "XS YS XE YE | XS YS THS XE YE THE"
STEP_HELP = ("Swing (left) sole start and landing, m, in the support (right) sole frame; with 6 numbers also its yaw "
             "at the start and at the landing, rad (a turning step).")
YAW_START = typer.Option(None, "--yaw-start", metavar="RAD",
                         help="Swing sole yaw at the start, rad (with 4 numbers; default 0).")
YAW_END = typer.Option(None, "--yaw-end", metavar="RAD",
                       help="Swing sole yaw at the landing, rad (with 4 numbers; default 0).")


def _step_args(values: list[str], yaw_start: str | None, yaw_end: str | None) -> list[float]:
    """The step of the command line: 4 numbers (plus --yaw-start/--yaw-end: a turning step) or 6."""
    if len(values) == 6:
        if yaw_start is not None or yaw_end is not None:
            fail("give the yaws either as the 3rd and 6th of 6 numbers or with --yaw-start/--yaw-end, not both")
        return _float_args(values, TURNING_STEP_NAMES)
    if len(values) != 4:
        fail(f"expected 4 numbers {' '.join(n.upper() for n in STEP_NAMES)} or 6 "
             f"{' '.join(n.upper() for n in TURNING_STEP_NAMES)}, got {len(values)}")
    xs, ys, xe, ye = _float_args(values, STEP_NAMES)
    if yaw_start is None and yaw_end is None:
        return [xs, ys, xe, ye]
    yaw_s, yaw_e = _float_args(["0" if yaw_start is None else yaw_start, "0" if yaw_end is None else yaw_end],
                               ("--yaw-start", "--yaw-end"))
    return [xs, ys, yaw_s, xe, ye, yaw_e]


ROBOT_OPTION = typer.Option(None, "--robot", help="Robot: a shipped description (talos, romeo, g1) or the path of a "
                            "description file (default: params [robot].name).")


@app.command(context_settings=NUMERIC_ARGS)
def gait(
    coords: list[str] = typer.Argument(..., metavar=STEP_METAVAR, help=STEP_HELP),
    yaw_start: str | None = YAW_START,
    yaw_end: str | None = YAW_END,
    out: Path | None = typer.Option(None, "--out", help="Save the trajectory to this HDF5 file."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    robot: str | None = ROBOT_OPTION,
    params_file: Path | None = typer.Option(
        None, "--params", help=f"Parameters file ([robot], [gait]; {PARAMS_DEFAULT})."
    ),
) -> None:
    """Walk one step transition (on Talos unless --robot) and print a summary."""
    from pipeline import params as params_mod
    from pipeline.fileio import check_writable
    from pipeline.gait.summary import format_gait_summary
    from pipeline.gait.trajectory_file import save_trajectory
    from pipeline.gait.walk import walk_step
    from pipeline.robot.model import configuration_names, load_robot

    step = _step_args(coords, yaw_start, yaw_end)
    try:
        gait_params = params_mod.gait_params(params_file)
        robot = params_mod.robot_params(params_file, name=robot).name
        model = load_robot(robot)
        if out is not None:
            check_writable(Path(out).parent)  # before the walk, not after
        traj = walk_step(step, gait_params, robot)
        summary = {"robot": model.name, **traj.summary()}
        if out is not None:
            save_trajectory(traj, out, configuration_names(model.model))
            summary["saved_to"] = str(out)
    except ValueError as exc:
        fail(str(exc))
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
        return
    typer.echo(format_gait_summary(summary))


@app.command("show", context_settings=NUMERIC_ARGS)
def show(
    coords: list[str] = typer.Argument(None, metavar=f"[{STEP_METAVAR}]", help=STEP_HELP),
    yaw_start: str | None = YAW_START,
    yaw_end: str | None = YAW_END,
    trajectory: Path | None = typer.Option(
        None, "--trajectory", help="Show this saved step trajectory (blink gait --out) instead of walking a step."
    ),
    out: Path = typer.Option(Path("reports/step.html"), "--out", help="The page to write (self-contained HTML)."),
    screenshot: Path | None = typer.Option(
        None, "--screenshot", help="Also save a PNG of the page as headless Chromium draws it (needs chromium)."
    ),
    robot: str | None = ROBOT_OPTION,
    params_file: Path | None = typer.Option(
        None, "--params", help=f"Parameters file ([robot], [gait], [oracle]; {PARAMS_DEFAULT})."
    ),
) -> None:
    """Walk one step (or read a saved one) and write a 3-D page of it: the robot's meshes animated, CoM and ZMP traces,
    support polygons, and what fails when the step is infeasible. Opens from disk, no network."""
    from pipeline import params as params_mod
    from pipeline.fileio import check_writable

    if (trajectory is None) == (not coords):
        fail("give either the step XS YS XE YE (or XS YS THS XE YE THE) or --trajectory FILE.h5")
    if trajectory is not None and (yaw_start is not None or yaw_end is not None):
        fail("--yaw-start and --yaw-end go with a step, not with --trajectory (the file holds its step)")
    step = _step_args(coords, yaw_start, yaw_end) if coords else None
    try:
        from stages.walking import robot_and_oracle

        robot, oracle = robot_and_oracle(params_file, robot)
        gait_params = params_mod.gait_params(params_file)
        traj = None
        if trajectory is not None:
            from pipeline.gait.trajectory_file import load_trajectory, trajectory_joint_names
            from pipeline.robot.model import configuration_names, load_robot

            traj = load_trajectory(trajectory)  # a bad file is refused before anything is written
            names = trajectory_joint_names(trajectory)
            model = load_robot(robot)
            if names is not None and names != configuration_names(model.model):
                raise ValueError(f"{trajectory} was walked by another robot than {model.name} (its joints: "
                                 f"{', '.join(names[7:10])}, ...): give its --robot or --params")
        check_writable(Path(out).parent)
        if traj is None:
            from pipeline.gait.walk import walk_step

            traj = walk_step(step, gait_params, robot)
        from pipeline.viewer.step_page import write_step_page

        if screenshot is not None:
            from pipeline.viewer.browser import chromium

            check_writable(Path(screenshot).parent)
            if chromium() is None:
                raise ValueError("--screenshot needs Chromium (apt-get install chromium)")
        path, verdict = write_step_page(traj, out, oracle, robot)
        if screenshot is not None:
            from pipeline.viewer.browser import render

            render(path, screenshot)
    except ValueError as exc:
        fail(str(exc))
    typer.echo(f"f = {verdict.f:.4f} ({'feasible' if verdict.f > 0 else 'infeasible'}, limiting term "
               f"{verdict.limiting}); wrote {path}" + (f" and {screenshot}" if screenshot is not None else ""))


@app.command("f", context_settings=NUMERIC_ARGS)
def feasibility(
    coords: list[str] = typer.Argument(..., metavar=STEP_METAVAR, help=STEP_HELP),
    yaw_start: str | None = YAW_START,
    yaw_end: str | None = YAW_END,
    as_json: bool = typer.Option(False, "--json", help="Print f and all terms as JSON."),
    robot: str | None = ROBOT_OPTION,
    params_file: Path | None = typer.Option(
        None, "--params", help=f"Parameters file ([robot], [gait], [oracle]; {PARAMS_DEFAULT})."
    ),
) -> None:
    """Evaluate the feasibility f of one step transition (f > 0: feasible) and print its terms."""
    from pipeline import params as params_mod
    from pipeline.oracle.feasibility import evaluate

    step = _step_args(coords, yaw_start, yaw_end)
    try:
        from stages.walking import robot_and_oracle

        gait_params = params_mod.gait_params(params_file)
        robot, oracle = robot_and_oracle(params_file, robot)
        batch = evaluate([step], gait_params, oracle, robot)
    except ValueError as exc:
        fail(str(exc))
    row = batch.row(0)
    if as_json:
        typer.echo(json.dumps(row, indent=2))
        return
    verdict = "FEASIBLE" if row["feasible"] else "INFEASIBLE"
    typer.echo(f"f = {row['f']:+.4f}  {verdict}  (limiting: {row['limiting_term']})")
    if row["status"] != "ok":
        typer.echo(f"evaluation error: {row['message']}")
        return
    dt = gait_params.control_period  # worst ticks count control periods
    for name in batch.term_names:
        tick = row["worst_ticks"][name]
        when = f"t = {tick * dt:.3f} s" if tick >= 0 else "whole trajectory"
        typer.echo(f"  {name:18s} {row['terms'][name]:+9.4f}   margin {row['margins'][name]:+.5f}   ({when})")
    typer.echo(f"  ik residual        {row['ik_residual']:.2e}")


@app.command()
def sample(
    budget: int | None = typer.Option(None, "--budget", help="Number of samples (default: params.yaml [sample])."),
    seed: int | None = typer.Option(None, "--seed", help="Seed of the sample sequence."),
    jobs: int | None = typer.Option(None, "--jobs", help="Local worker processes."),
    out: Path | None = typer.Option(None, "--out", help="Samples file (default data/samples.h5)."),
    chunk_size: int | None = typer.Option(None, "--chunk-size", help="Samples per atomic chunk."),
    backend: str = typer.Option("loky", "--backend", help="loky (local cores) or dask (a dask.distributed cluster)."),
    scheduler: str | None = typer.Option(None, "--scheduler", help="dask scheduler address, with --backend dask."),
    resume: bool = typer.Option(
        True,
        "--resume/--no-resume",
        help="Continue an interrupted run (default). --no-resume refuses to touch an existing file.",
    ),
    robot: str | None = ROBOT_OPTION,
    params_file: Path | None = typer.Option(None, "--params", help=f"Parameters file ({PARAMS_DEFAULT})."),
) -> None:
    """Sample the step box uniformly with the real oracle into data/samples.h5 (parallel, resumable)."""
    from stages import sample as stage

    try:
        if not resume:
            from pipeline import params as params_mod
            from pipeline.sampling.uniform import SampleStore

            p = params_mod.sample_params(params_file, out=str(out) if out else None)
            store = SampleStore(p.out)
            if store.path.exists() or store.journal.exists():
                fail(f"{store.path} (or its journal) exists and --no-resume was given; remove it or use --out")
        summary = stage.run(params_file, backend=backend, scheduler=scheduler, robot=robot, budget=budget, seed=seed,
                            jobs=jobs, out=str(out) if out else None, chunk_size=chunk_size)
    except ValueError as exc:
        fail(str(exc))
    typer.echo(stage.describe(summary))


@app.command()
def refine(
    budget: int | None = typer.Option(None, "--budget", help="New f evaluations chosen by the tree."),
    rule: str | None = typer.Option(
        None, "--rule", help="tree2010 (the paper's box tree), straddle or active (uncertainty sampling)."),
    rho_boost: float | None = typer.Option(None, "--rho-boost", help="Probability of sampling the frontier boxes."),
    seed: int | None = typer.Option(None, "--seed", help="Seed of the tree's choices."),
    batch: int | None = typer.Option(None, "--batch", help="Points per round."),
    lookahead: bool | None = typer.Option(
        None, "--lookahead/--no-lookahead", help="Rule tree2010: propose each round while the previous one is "
        "evaluated, from the tree one round behind (the workers never wait for the tree)."),
    jobs: int | None = typer.Option(None, "--jobs", help="Local worker processes."),
    samples: Path | None = typer.Option(None, "--samples", help="Initial samples (default data/samples.h5)."),
    out: Path | None = typer.Option(None, "--out", help="Tree file (default data/tree.h5)."),
    backend: str = typer.Option("loky", "--backend", help="loky (local cores) or dask."),
    scheduler: str | None = typer.Option(None, "--scheduler", help="dask scheduler address."),
    robot: str | None = ROBOT_OPTION,
    params_file: Path | None = typer.Option(None, "--params", help=f"Parameters file ({PARAMS_DEFAULT})."),
) -> None:
    """Grow the adaptive box tree from the samples with the real oracle (parallel, resumable)."""
    from stages import refine as stage

    try:
        summary = stage.run(params_file, backend=backend, scheduler=scheduler, jobs=jobs, robot=robot, budget=budget,
                            rule=rule, rho_boost=rho_boost, seed=seed, batch=batch, lookahead=lookahead,
                            samples=str(samples) if samples else None, out=str(out) if out else None)
    except ValueError as exc:
        fail(str(exc))
    typer.echo(stage.describe(summary))


def _stage(name: str, params_file: Path | None, **kwargs) -> None:
    """Run stages.<name> and print its summary; bad input exits 2 in one line."""
    import importlib

    from pipeline.model.evaluator import EvaluatorFileError

    stage = importlib.import_module(f"stages.{name}")
    try:
        result = stage.run(params_file, **kwargs)
    except (ValueError, EvaluatorFileError) as exc:
        fail(str(exc))
    typer.echo(stage.describe(result))


PARAMS_OPTION = typer.Option(None, "--params", help=f"Parameters file or preset ({PARAMS_DEFAULT}).")


@app.command()
def fit(params_file: Path | None = PARAMS_OPTION) -> None:
    """Fit the footstep model on the walked samples of data/tree.h5: by default (model.kind: steps) boosted trees
    on step features chosen by cross-validation, behind a box-tree gate; model.kind: leaves fits the paper's leaf
    models instead."""
    _stage("fit", params_file)


@app.command()
def export(
    params_file: Path | None = PARAMS_OPTION,
    format: str = typer.Option("npz", "--format", help="npz (the evaluator) or c (also a C99 header of it)."),
    model: Path | None = typer.Option(None, "--model", help="With --format c: the evaluator to convert (default: "
                                      "the one exported now, models/<name>.npz)."),
    out: Path | None = typer.Option(None, "--out", help="With --format c: the header (default: models/<name>.h, "
                                    "<name> the model file's without .npz)."),
    robot: str | None = ROBOT_OPTION,
) -> None:
    """Write the compact evaluator models/<name>.npz (numpy + numba to load, checksummed), or with --format c a
    dependency-free C99 header of an evaluator for C and C++ planners."""
    _stage("export", params_file, format=format, model=model, out=out, robot=robot)


@app.command("evaluate")
def evaluate_model(params_file: Path | None = PARAMS_OPTION, robot: str | None = ROBOT_OPTION) -> None:
    """Measure the evaluator on fresh uniform test steps against the true f, beside an RBF SVC baseline."""
    _stage("evaluate", params_file, robot=robot)


@app.command()
def publish(
    version: str | None = typer.Option(None, "--version", help="Release version (default params [model].version)."),
    params_file: Path | None = PARAMS_OPTION,
) -> None:
    """Release models/<name>.npz as models/registry/<name>/<version>/ (model card, SHA-256 sums; never overwrites)."""
    _stage("publish", params_file, version=version)


@app.command("record-walks")
def record_walks(params_file: Path | None = PARAMS_OPTION) -> None:
    """Record the walks of params [mpc] (closed-loop LMPC, exact solver) into data/walks/*.h5."""
    _stage("record_walks", params_file)


@app.command("bench-mpc")
def bench_mpc(
    walks: list[Path] | None = typer.Option(None, "--walks", help="Walk files (default data/walks/*.h5)."),
    out: Path | None = typer.Option(None, "--out", help="Report folder (default reports/mpc/)."),
    params_file: Path | None = PARAMS_OPTION,
) -> None:
    """Benchmark PLDP against quadprog, DAQP, ProxQP and OSQP on every recorded QP."""
    _stage("bench_mpc", params_file, walks=walks, out=out)


def _obstacles(extra: list[str]) -> list[tuple[float, ...]]:
    """``--obstacle XMIN YMIN XMAX YMAX`` groups from the arguments typer left over (it has no repeated 4-tuples)."""
    out, i = [], 0
    while i < len(extra):
        if extra[i] != "--obstacle":
            fail(f"unexpected argument {extra[i]!r} (obstacles: --obstacle XMIN YMIN XMAX YMAX)")
        out.append(tuple(_float_args(extra[i + 1: i + 5], ("xmin", "ymin", "xmax", "ymax"))))
        i += 5
    return out


MODEL_OPTION = typer.Option(None, "--model", help="Evaluator file (default: the shipped release --release).")
RELEASE_OPTION = typer.Option(None, "--release", metavar="NAME",
                              help="A shipped release by name, its newest version: talos_step (the default) or "
                                   "talos_step_yaw (turning steps).")


def _planner_model(model_path: Path | None, release: str | None):
    """The model a planner command asks: the file ``--model``, or the shipped release ``--release`` (default
    talos_step); ``ValueError`` for both."""
    from pipeline.model import Evaluator, release_model

    if model_path is not None and release is not None:
        raise ValueError("give either --model (a file) or --release (a shipped release's name), not both")
    return Evaluator.load(model_path) if model_path is not None else release_model(release or "talos_step")


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def plan(
    ctx: typer.Context,
    goal: tuple[float, float] = typer.Option(..., "--goal", help="Goal of the feet's midpoint X Y, m."),
    goal_yaw: float | None = typer.Option(None, "--goal-yaw", metavar="RAD",
                                          help="Heading the stance ends with, rad (a turning-step model: --release "
                                               "talos_step_yaw)."),
    start: tuple[float, float] = typer.Option((0.0, 0.085), "--start", help="Start of the feet's midpoint X Y, m."),
    model_path: Path | None = MODEL_OPTION,
    release: str | None = RELEASE_OPTION,
    check: bool = typer.Option(True, "--check/--no-check", help="Walk every planned step with the real oracle."),
    walk: bool = typer.Option(True, "--walk/--no-walk", help="Walk the plan with the LMPC and PLDP (2 iterations)."),
    out: Path = typer.Option(Path("reports/plan"), "--out", help="Report folder (plan.json, plan.png)."),
) -> None:
    """Plan footsteps to a goal around obstacles with the model (weighted A*), check them with the true f.
    Obstacles: --obstacle XMIN YMIN XMAX YMAX (m, repeatable), forbidden ground rectangles."""
    from pipeline.fileio import check_writable
    from pipeline.model import EvaluatorFileError
    from pipeline.planner import Obstacle
    from pipeline.planner import plan as plan_steps
    from pipeline.planner.report import check_plan, write_plan_report
    from pipeline.planner.walk import walk_plan

    try:
        check_writable(out)  # before the search, not after
        model = _planner_model(model_path, release)
        obstacles = [Obstacle(*o) for o in _obstacles(list(ctx.args))]
        result = plan_steps(model, start=start, goal=goal, obstacles=obstacles, goal_yaw=goal_yaw)
        true_f = check_plan(result) if check and result.reached else None
        walked = walk_plan(result) if walk and result.reached else None
        paths = write_plan_report(result, out, true_f=true_f, walk=walked)
    except (ValueError, EvaluatorFileError) as exc:
        fail(str(exc))
    for i, foot in enumerate(result.swing):
        x, y = result.feet[i + 1][foot]
        f = "" if true_f is None else f"  f {true_f[i]:+.3f}"
        pose = f"({x:+.3f}, {y:+.3f}) m" if result.yaw is None else \
            f"({x:+.3f}, {y:+.3f}, {result.yaw[i + 1][foot]:+.3f}) m, rad"
        typer.echo(f"{i + 1:3d} {('left', 'right')[foot]:5s} -> {pose}  f_hat {result.f_hat[i]:+.3f}{f}")
    status = (f"{len(result.swing)} steps" if result.reached else f"no plan: {result.reason}")
    checked = "" if true_f is None else f"; true f > 0 for {int((true_f > 0).sum())} of {len(true_f)} steps"
    typer.echo(f"{status}; {result.expansions} expansions, {result.checks} transition checks in "
               f"{1e3 * result.seconds:.0f} ms{checked}")
    if walked is not None:
        worst = 1e3 * walked.zmp_excess.max()  # mm outside the support rectangle; <= 0: inside by -worst
        closest = (f"up to {worst:.3f} mm outside" if not walked.zmp_inside else
                   f"at least {math.floor(-10 * worst) / 10:.1f} mm inside" if worst <= -0.1 else
                   "less than 0.1 mm from its edge")
        typer.echo(f"walked by the LMPC with PLDP (warm, at most {walked.iterations.max()} iterations per QP): ZMP "
                   f"{'inside' if walked.zmp_inside else 'OUTSIDE'} the support at all {walked.time.size} samples "
                   f"({closest})")
    typer.echo(f"wrote {paths['json']} and {paths['png']}")
    if not result.reached:
        raise typer.Exit(1)


@app.command()
def correct(
    model_path: Path | None = MODEL_OPTION,
    release: str | None = RELEASE_OPTION,
    out: Path = typer.Option(Path("reports/correct"), "--out", help="Report folder (correct.json, correct.png)."),
) -> None:
    """Walk a scripted hand-guided reference (forward, sideways, sudden pulls; with a turning-step model also a turn
    in place, a curve and a sudden twist), correcting online every landing the model rejects; check the executed
    steps with the true f and walk them with the LMPC and PLDP."""
    from pipeline.fileio import check_writable
    from pipeline.model import EvaluatorFileError
    from pipeline.planner.correct import guided_reference, guided_walk
    from pipeline.planner.report import check_plan, write_correction_report
    from pipeline.planner.walk import walk_plan

    try:
        check_writable(out)
        model = _planner_model(model_path, release)
        turning = model.lower.size == 6
        times, velocity = guided_reference(turn=turning)
        result = guided_walk(model, velocity)
        true_f = check_plan(result.plan)
        walked = walk_plan(result.plan)
        paths = write_correction_report(result, out, true_f, walked, times, velocity)
    except (ValueError, EvaluatorFileError) as exc:
        fail(str(exc))
    for i, foot in enumerate(result.plan.swing):
        d, e = result.desired[i], result.executed[i]
        mark = "corrected" if result.corrected[i] else "kept     "
        dy, ey = (f", {result.desired_yaw[i]:+.3f}", f", {result.executed_yaw[i]:+.3f}") if turning else ("", "")
        typer.echo(f"{i + 1:3d} {('left', 'right')[foot]:5s} desired ({d[0]:+.3f}, {d[1]:+.3f}{dy}) {mark} -> "
                   f"({e[0]:+.3f}, {e[1]:+.3f}{ey}) {'m, rad' if turning else 'm'}  {result.decision_us[i]:6.1f} us  "
                   f"f {true_f[i]:+.3f}")
    inside = "inside" if walked.zmp_inside else "OUTSIDE"
    typer.echo(f"{int(result.corrected.sum())} of {len(true_f)} landings corrected; decision "
               f"{result.decision_us.mean():.1f} us mean, {result.decision_us.max():.1f} us max (each swing start "
               f"prepared before its desired landing, {result.prepare_us.mean():.0f} us mean); true f > 0 for "
               f"{int((true_f > 0).sum())} of {len(true_f)} executed steps; walked with PLDP: ZMP {inside} the "
               f"support at all {walked.time.size} samples")
    typer.echo(f"wrote {paths['json']} and {paths['png']}")


@app.command()
def run(params_file: Path | None = PARAMS_OPTION, robot: str | None = ROBOT_OPTION) -> None:
    """Run the whole pipeline on the embedded default: walk a step, slice f (and turning steps), sample, refine, fit,
    export, evaluate, publish; record walks and benchmark the MPC solvers (the same stages as `dvc repro`).
    ``--robot`` goes to every stage that walks a robot."""
    walking = ("gait_demo", "f_slice", "yaw_slice", "sample", "refine", "export", "evaluate")
    for name in ("gait_demo", "f_slice", "yaw_slice", "sample", "refine", "tree_demo", "fit", "export", "evaluate",
                 "publish", "record_walks", "bench_mpc"):
        _stage(name, params_file, **({"robot": robot} if name in walking and robot is not None else {}))


def main() -> None:
    """Console-script entry point."""
    from pipeline.signals import run_main

    run_main(app)


if __name__ == "__main__":
    main()
