"""The blink CLI, run as a real subprocess (what users type)."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.gait.trajectory_file import load_trajectory
from pipeline.params import model_params
from tests.conftest import tiny_params

REPO = Path(__file__).resolve().parents[1]


def blink(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "pipeline.cli", *args],
        cwd=cwd or REPO,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        timeout=300,
    )


@pytest.mark.parametrize("command, words", [("gait", "[robot], [gait]"), ("publish", "params [model].version"),
                                            ("record-walks", "params [mpc]")])
def test_help_keeps_bracketed_words(command, words):
    # Issue #20: rich markup used to eat "[gait]" and the like from the help strings.
    result = blink(command, "--help")
    assert result.returncode == 0
    assert words in " ".join(result.stdout.split())


def test_refine_offers_lookahead_both_ways():
    result = blink("refine", "--help")
    assert result.returncode == 0
    assert "--lookahead" in result.stdout and "--no-lookahead" in result.stdout


def test_gait_json_and_out(tmp_path):
    out = tmp_path / "step.h5"
    res = blink("gait", "0.0", "0.17", "0.2", "0.17", "--json", "--out", str(out))
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    assert summary["ik_converged"] is True
    assert abs(summary["final_left_sole_m"][0] - 0.2) < 1e-3
    assert summary["max_zmp_tracking_error_m"] > 0
    traj = load_trajectory(out)
    assert traj.q.shape[1] == 19


def test_f_json_and_text():
    res = blink("f", "0.0", "0.17", "0.1", "-0.05", "--json")
    assert res.returncode == 0, res.stderr
    row = json.loads(res.stdout)
    assert row["feasible"] is False and row["limiting_term"] == "collision"
    res = blink("f", "0.0", "0.17", "0.2", "0.17")
    assert res.returncode == 0 and "FEASIBLE" in res.stdout and "collision" in res.stdout


def test_f_times_use_the_control_period(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("gait:\n  control_period: 0.01\n")
    args = ("f", "0.0", "0.17", "0.2", "0.17", "--params", str(params))
    text, as_json = blink(*args), blink(*args, "--json")
    assert text.returncode == 0 and as_json.returncode == 0, text.stderr + as_json.stderr
    tick = json.loads(as_json.stdout)["worst_ticks"]["collision"]
    assert tick > 0
    line = next(li for li in text.stdout.splitlines() if li.strip().startswith("collision"))
    assert f"(t = {tick * 0.01:.3f} s)" in line


@pytest.mark.parametrize("args, needle", [
    (("sample", "--budget", "0"), "budget"),
    (("sample", "--budget", "4", "--backend", "dask"), "scheduler"),
    (("f", "0", "0.17", "inf", "0.17"), "non-finite"),
    (("f", "0", "0.17", "0.2", "0.17", "--robot", "nao"), "unknown robot"),
    (("sample", "--budget", "4", "--robot", "nao"), "unknown robot"),
])
def test_sample_and_f_bad_input(tmp_path, args, needle):
    res = blink(*args, cwd=tmp_path)
    assert res.returncode == 2 and needle in res.stderr and "Traceback" not in res.stderr


def test_other_robots_from_the_command_line(tmp_path):
    """#14: a robot's preset or description file on the command line; a bad description is one line naming the
    field, exit code 2."""
    talos = (REPO / "pipeline/robot/descriptions/talos.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(talos.replace("leg_left_3_joint, leg_left_4", "leg_left_9_joint, leg_left_4"))
    res = blink("f", "0", "0.17", "0.2", "0.17", "--robot", str(bad))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "legs.left[2]: the model has no joint 'leg_left_9_joint'" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    res = blink("gait", "0", "0.192", "0.15", "0.192", "--params", str(REPO / "presets/romeo.yaml"), "--json")
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    assert summary["robot"] == "romeo" and summary["final_left_sole_m"] == pytest.approx([0.15, 0.192, 0.0], abs=1e-6)


def test_gait_text_and_negative_coordinates():
    res = blink("gait", "0.0", "0.17", "0.05", "-0.05")
    assert res.returncode == 0, res.stderr
    assert "max IK residual" in res.stdout and "final left sole" in res.stdout


def test_turning_steps_as_six_numbers_or_yaw_options(tmp_path):
    six = blink("f", "0", "0.17", "0.1", "0.2", "0.2", "0.3", "--json")
    options = blink("f", "0", "0.17", "0.2", "0.2", "--yaw-start", "0.1", "--yaw-end", "0.3", "--json")
    assert six.returncode == 0 and options.returncode == 0, six.stderr + options.stderr
    assert json.loads(six.stdout) == json.loads(options.stdout)
    assert json.loads(six.stdout)["step"] == [0.0, 0.17, 0.1, 0.2, 0.2, 0.3]
    out = tmp_path / "turn.h5"
    res = blink("gait", "0", "0.17", "0.2", "0.2", "--yaw-end", "-0.25", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert "final left yaw      -0.2500 rad" in res.stdout
    assert load_trajectory(out).step.tolist() == [0.0, 0.17, 0.0, 0.2, 0.2, -0.25]


@pytest.mark.parametrize(
    "args",
    [
        ("f", "0", "0.17", "0.1", "0.2", "0.2", "0.3", "--yaw-end", "0.3"),
        ("f", "0", "0.17", "0.1", "0.2", "0.2", "nan"),
        ("gait", "0", "0.17", "0.1", "0.2", "0.2", "0.3", "1"),
        ("gait", "0", "0.17", "0.2"),
        ("gait", "0", "nan", "0.2", "0.17"),
        ("gait", "0", "abc", "0.2", "0.17"),
        ("gait", "0", "0.17", "0.2", "0.17", "9"),
    ],
)
def test_gait_bad_input_one_line_exit_2(args):
    res = blink(*args)
    assert res.returncode == 2
    assert res.stderr.strip().count("\n") == 0 and res.stderr.startswith("error:")
    assert "Traceback" not in res.stderr


def test_bad_params_file_one_line_exit_2(tmp_path):
    bad = tmp_path / "params.yaml"
    bad.write_text("gait:\n  single_support: -1\n")
    res = blink("gait", "0", "0.17", "0.2", "0.17", "--params", str(bad))
    assert res.returncode == 2 and "single_support must be > 0" in res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize(
    "text, needle", [(None, "no such params file"), ("gaitt:\n  swing_height: 0.05\n", "unknown section(s) gaitt")]
)
def test_missing_params_file_or_unknown_section_one_line_exit_2(tmp_path, text, needle):
    path = tmp_path / "params.yaml"
    if text is not None:
        path.write_text(text)
    res = blink("gait", "0", "0.17", "0.2", "0.17", "--params", str(path))
    assert res.returncode == 2 and needle in res.stderr and res.stderr.strip().count("\n") == 0, res.stderr


@pytest.mark.slow
def test_run_main_job(tmp_path):
    (tmp_path / "params.yaml").write_text(tiny_params((REPO / "params.yaml").read_text()))
    res = blink("run", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    version = model_params(tmp_path / "params.yaml").version
    for rel in ("data/gait/default_step.h5", "reports/gait/summary.json", "reports/gait/default_step.png",
                "reports/f_slice.png", "data/f_slice.h5", "reports/yaw_slice.png", "data/yaw_slice.h5",
                "data/samples.h5", "data/tree.h5", "models/talos_step.npz",
                "reports/metrics.json", f"models/registry/talos_step/{version}/model_card.json"):
        assert (tmp_path / rel).stat().st_size > 0, rel
    summary = json.loads((tmp_path / "reports/gait/summary.json").read_text())
    assert summary["ik_converged"]
    # a smaller [model].test_budget measures the first steps of the same test sequence, not all of those on disk
    params = (tmp_path / "params.yaml").read_text()
    budget = model_params(tmp_path / "params.yaml").test_budget
    assert f"  test_budget: {budget} " in params
    (tmp_path / "params.yaml").write_text(params.replace(f"  test_budget: {budget} ", f"  test_budget: {budget // 2} "))
    res = blink("evaluate", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / "reports/metrics.json").read_text())["test_samples"] == budget // 2
    # a model of other training data beside this run's tree: refused before anything is measured or written
    release = REPO / "pipeline/model/releases/talos_step/0.5.0/talos_step.npz"
    (tmp_path / "models/talos_step.npz").write_bytes(release.read_bytes())
    res = blink("evaluate", cwd=tmp_path)
    assert res.returncode == 2 and "was trained on another tree file than data/tree.h5" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_no_help_text_has_empty_brackets_or_double_spaces():
    """#20 item 3, for every subcommand: the help strings as click renders them (no markup layer in between)."""
    import typer.main

    from pipeline.cli import app

    group = typer.main.get_command(app)
    texts = [("blink", group.help or "")]
    for name, command in group.commands.items():
        texts.append((name, command.help or ""))
        texts += [(f"{name} {p.name}", getattr(p, "help", None) or "") for p in command.params]
    assert len(texts) > 20
    for where, text in texts:
        flat = re.sub(r"\s*\n\s*", " ", text.strip())  # line breaks of the source are not double spaces
        for bad in ("()", "[]", "( ", " )", "[ ", " ]", "  "):
            assert bad not in flat, f"{where}: {bad!r} in {flat!r}"
        assert not re.search(r" [.,;:](\s|$)", flat), f"{where}: a space before punctuation in {flat!r}"


def test_gait_out_that_cannot_be_written_fails_before_the_walk(tmp_path):
    """#13 item 7: a read-only or impossible --out used to fail only after the work."""
    (tmp_path / "file").write_text("x")
    res = blink("gait", "0.0", "0.17", "0.2", "0.17", "--out", str(tmp_path / "file" / "step.h5"))
    assert res.returncode == 2 and "cannot write there" in res.stderr and "max ZMP" not in res.stdout


def test_plan_prints_checked_steps_and_writes_the_report(tmp_path):
    res = blink("plan", "--goal", "1.5", "0.085", "--obstacle", "0.6", "-0.4", "0.9", "0.25", "--out",
                str(tmp_path / "plan"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    n = int(lines[-3].split()[0])
    assert f"true f > 0 for {n} of {n} steps" in lines[-3]
    assert "ZMP inside the support at all" in lines[-2] and lines[-1].startswith("wrote ")
    doc = json.loads((tmp_path / "plan" / "plan.json").read_text())
    assert doc["reached"] and doc["all_true_f_positive"] and len(doc["steps"]) == n
    assert doc["walk"]["zmp_inside_every_sample"] and doc["walk"]["max_pldp_iterations"] <= 2
    # the ZMP's closest approach to the support's edge, as printed and as in the JSON
    closest = -1e3 * doc["walk"]["max_zmp_excess_m"]  # mm inside
    if "(at least " in lines[-2]:  # rounded down to 0.1 mm: never more than the JSON says
        said = float(lines[-2].split("(at least ")[1].split(" mm inside)")[0])
        assert closest - 0.1 < said <= closest
    else:  # the MPC keeps the ZMP on the edge of the support when its bound is active
        assert "(less than 0.1 mm from its edge)" in lines[-2] and -1e-3 <= closest < 0.1
    assert (tmp_path / "plan" / "plan.png").stat().st_size > 10_000
    bad = blink("plan", "--goal", "0.7", "0.0", "--obstacle", "0.6", "-0.4", "0.9", "0.25", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.strip().startswith("error: the goal (0.7, 0) is inside an obstacle")
    (tmp_path / "a_file").write_text("x")
    unwritable = blink("plan", "--goal", "1", "0.085", "--out", str(tmp_path / "a_file"), cwd=tmp_path)
    assert unwritable.returncode == 2 and "cannot write there" in unwritable.stderr


def test_plan_with_the_turning_release_reaches_a_goal_yaw(tmp_path):
    res = blink("plan", "--release", "talos_step_yaw", "--goal", "1", "1.5", "--goal-yaw", "1.5708", "--out",
                str(tmp_path / "plan"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    doc = json.loads((tmp_path / "plan" / "plan.json").read_text())
    assert doc["reached"] and doc["all_true_f_positive"] and doc["walk"]["zmp_inside_every_sample"]
    assert abs(np.mean([s["landing_yaw_rad"] for s in doc["steps"][-2:]]) - 1.5708) <= 0.15
    assert set(doc["steps"][0]["transition"]) == {"x_s", "y_s", "theta_s", "x_e", "y_e", "theta_e"}
    bad = blink("plan", "--goal", "1", "0", "--goal-yaw", "0.5", cwd=tmp_path)
    assert bad.returncode == 2 and "needs a turning-step model" in bad.stderr


def test_correct_prints_every_decision_and_writes_the_report(tmp_path):
    res = blink("correct", "--out", str(tmp_path / "c"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    summary = res.stdout.strip().splitlines()[-2]
    n = int(summary.split(" of ")[1].split()[0])
    assert f"true f > 0 for {n} of {n} executed steps" in summary and "ZMP inside" in summary
    doc = json.loads((tmp_path / "c" / "correct.json").read_text())
    assert doc["all_true_f_positive"] and doc["walk"]["zmp_inside_every_sample"] and doc["corrected"] >= 3
    assert all(s["prepare_us"] > 0 for s in doc["steps"]) and "prepared before its desired landing" in summary


def test_correct_with_the_turning_release_turns_and_refuses_two_models(tmp_path):
    res = blink("correct", "--release", "talos_step_yaw", "--out", str(tmp_path / "c"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "m, rad" in res.stdout and "ZMP inside" in res.stdout.strip().splitlines()[-2]
    doc = json.loads((tmp_path / "c" / "correct.json").read_text())
    assert doc["all_true_f_positive"] and doc["walk"]["zmp_inside_every_sample"]
    assert max(abs(s["executed_yaw_rad"]) for s in doc["steps"]) > 0.5
    assert any(s["hand_yaw_rate_rad_s"] != 0 for s in doc["steps"])
    for args, needle in ((("--release", "talos_step", "--model", "m.npz"), "not both"),
                         (("--release", "nope"), "no shipped release named 'nope'")):
        bad = blink("correct", *args, cwd=tmp_path)
        assert bad.returncode == 2 and needle in bad.stderr and bad.stderr.strip().count("\n") == 0


@pytest.mark.parametrize("args, needle", [
    (("f", "0", "0.17", "0.2", "0.2", "--yaw-end", "abc"), "--yaw-end must be a number"),
    (("f", "0", "0.17", "0", "0.2", "0.2", "20"), "yaws are in rad"),
    (("show", "--trajectory", "t.h5", "--yaw-end", "0.3"), "not with --trajectory"),
])
def test_turning_step_bad_input_one_line_exit_2(tmp_path, args, needle):
    res = blink(*args, cwd=tmp_path)
    assert res.returncode == 2 and needle in res.stderr, res.stderr
    assert res.stderr.strip().count("\n") == 0 and "Traceback" not in res.stderr
