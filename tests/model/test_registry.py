"""Publishing: complete releases, never overwritten, verified when loaded, pushed to a DVC remote."""

import json
import shutil
import subprocess

import numpy as np
import pytest

from pipeline.model.evaluator import Evaluator, EvaluatorFileError, write_evaluator
from pipeline.model.registry import dvc_command, load_release, publish


def _evaluator(path, shift=0.0):
    arrays = {
        "split_dim": np.array([0]), "split_value": np.array([0.0]), "children": np.array([[-1, -1]]),
        "leaf_row": np.array([0]), "center": np.zeros((1, 4)), "inv_half_width": np.ones((1, 4)),
        "coef": np.r_[0.5 + shift, np.zeros(14)][None, :], "lower": -np.ones(4), "upper": np.ones(4),
    }
    header = {"dim": 4, "threshold": 0.0, "robot": "talos", "training": {"tree_sha256": "ab" * 32}, "variant": "lsq"}
    write_evaluator(path, arrays, header)
    return path


def test_publish_then_load(tmp_path):
    model = _evaluator(tmp_path / "m.npz")
    metrics = {"model": {"precision": 0.99, "npv": 0.98, "recall": 0.9, "accuracy": 0.97, "n": 10},
               "latency": {"single_query_us": 2.0, "batch_steps_per_s": 1e7}, "training_samples": 123}
    with pytest.raises(ValueError, match="the metrics are not .*m.npz's .*unnamed model"):
        publish(model, metrics, tmp_path / "registry", "step", "1.0.0")  # #13 item 5: a hand-made metrics file
    with pytest.raises(ValueError, match="they measured 000000000000..."):
        publish(model, {**metrics, "model_checksum": "0" * 64}, tmp_path / "registry", "step", "1.0.0")
    assert not (tmp_path / "registry" / "step" / "1.0.0").exists()
    metrics["model_checksum"] = Evaluator.load(model).checksum
    folder = publish(model, metrics, tmp_path / "registry", "step", "1.0.0", params={"a": 1})
    assert sorted(p.name for p in folder.iterdir()) == ["README.md", "SHA256SUMS", "model_card.json", "step.npz"]
    card = json.loads((folder / "model_card.json").read_text())
    assert card["version"] == "1.0.0" and card["training"]["samples"] == 123 and card["params"] == {"a": 1}
    assert "99.00 %" in (folder / "README.md").read_text()
    ev = load_release(tmp_path / "registry", "step", "1.0.0")
    assert ev.feasible([0.1, 0.1, 0.1, 0.1])
    if shutil.which("sha256sum"):
        assert subprocess.run(["sha256sum", "-c", "SHA256SUMS"], cwd=folder, capture_output=True).returncode == 0


def test_never_overwrites_but_republishing_the_same_model_is_a_no_op(tmp_path):
    model = _evaluator(tmp_path / "m.npz")
    first = publish(model, None, tmp_path / "reg", "step", "1.0.0")
    before = (first / "model_card.json").read_text()
    assert publish(model, None, tmp_path / "reg", "step", "1.0.0") == first
    assert (first / "model_card.json").read_text() == before
    other = _evaluator(tmp_path / "other.npz", shift=0.1)
    with pytest.raises(ValueError, match="already exists with another model"):
        publish(other, None, tmp_path / "reg", "step", "1.0.0")
    newer = publish(other, None, tmp_path / "reg", "step", "1.0.1")
    assert (
        load_release(tmp_path / "reg", "step", "1.0.1").checksum
        != load_release(tmp_path / "reg", "step", "1.0.0").checksum
    )
    assert newer.name == "1.0.1"


def test_tampered_release_is_refused(tmp_path):
    folder = publish(_evaluator(tmp_path / "m.npz"), None, tmp_path / "reg", "step", "1.0.0")
    card = folder / "model_card.json"
    original = card.read_text()
    card.write_text(original.replace('"1.0.0"', '"9.9.9"'))
    with pytest.raises(EvaluatorFileError, match="model_card.json does not match its SHA-256"):
        load_release(tmp_path / "reg", "step", "1.0.0")
    card.write_text(original)
    (folder / "step.npz").unlink()
    with pytest.raises(EvaluatorFileError, match="missing"):
        load_release(tmp_path / "reg", "step", "1.0.0")
    with pytest.raises(EvaluatorFileError, match="not a release"):
        load_release(tmp_path / "reg", "step", "2.0.0")


def test_push_to_a_local_dvc_remote(tmp_path, monkeypatch):
    dvc = dvc_command()
    if dvc is None:
        pytest.skip("dvc is not installed (it is in the test extra)")
    repo, remote = tmp_path / "repo", tmp_path / "remote"
    repo.mkdir()
    for cmd in (["git", "init", "-q"], [dvc, "init", "-q"], [dvc, "remote", "add", "store", str(remote)]):
        assert subprocess.run(cmd, cwd=repo, capture_output=True).returncode == 0, cmd
    monkeypatch.chdir(repo)
    folder = publish(_evaluator(repo / "m.npz"), None, "models/registry", "step", "1.0.0", dvc_remote="store")
    assert (folder.parent / "1.0.0.dvc").exists()
    pushed = [p for p in remote.rglob("*") if p.is_file()]
    assert len(pushed) >= 4  # the release's files are in the remote's cache
    with pytest.raises(ValueError, match="dvc push failed"):
        publish(_evaluator(repo / "n.npz", 0.2), None, "models/registry", "step", "1.0.1", dvc_remote="nope")


def test_the_shipped_release_verifies_and_agrees_with_the_true_f_on_the_readme_steps():
    """The model that ships with blink (#20): loads with no run, card and sums verified, and on the README's steps
    and a line of forward landings it answers what the real oracle (walked here, not stored) says."""
    from pipeline.model import release_folder, release_model
    from pipeline.model.registry import shipped_versions
    from pipeline.oracle.feasibility import evaluate

    assert shipped_versions("talos_step")
    model = release_model("talos_step")
    card = json.loads((release_folder("talos_step") / "model_card.json").read_text())
    assert card["evaluator_checksum"] == model.checksum and card["training"]["samples"] <= 100_000
    steps = np.array([[0.0, 0.17, 0.2, 0.17], [0.0, 0.17, 0.1, -0.05]]
                     + [[0.0, 0.17, xe, 0.17] for xe in (-0.3, -0.2, -0.1, 0.0, 0.1, 0.25, 0.35)])
    f = evaluate(steps).f
    assert f[0] > 0 > f[1]  # the README's feasible step and its step through the support leg
    clear = np.abs(f) > 0.05  # away from the frontier, where the model's measured error lives
    assert clear.sum() >= 6
    np.testing.assert_array_equal(model.feasible(steps)[clear], f[clear] > 0)


def test_the_shipped_turning_release_agrees_with_the_true_f_on_turning_steps():
    """#15: the 6-D model ships too (schema version 3); on turning steps walked here by the real oracle (toe turned
    in and out, landings along a line at 0.2 rad, turned starts) it answers what f says away from the frontier, and
    it refuses a step of 4 numbers."""
    from pipeline.model import release_folder, release_model
    from pipeline.oracle.feasibility import evaluate

    model = release_model("talos_step_yaw")
    card = json.loads((release_folder("talos_step_yaw") / "model_card.json").read_text())
    assert model.dim == 6 and card["training"]["samples"] <= 300_000
    steps = np.array([[0.0, 0.17, 0.0, 0.2, 0.17, 0.3], [0.0, 0.17, 0.0, 0.0, 0.15, -0.4],
                      [0.0, 0.17, 0.0, 0.0, 0.15, 0.4], [0.1, 0.2, 0.2, 0.3, 0.22, 0.35]]
                     + [[0.0, 0.17, 0.0, xe, 0.2, 0.2] for xe in (-0.3, -0.15, 0.0, 0.15, 0.3, 0.4)])
    f = evaluate(steps).f
    clear = np.abs(f) > 0.05
    assert clear.sum() >= 8 and (f[clear] > 0).any() and (f[clear] < 0).any()
    np.testing.assert_array_equal(model.feasible(steps)[clear], f[clear] > 0)
    with pytest.raises(ValueError, match="6 coordinates"):
        model.feasible([0.0, 0.17, 0.2, 0.17])


@pytest.mark.parametrize("name, preset, width, clear", [("romeo_step", "presets/romeo.yaml", 0.192, 0.05),
                                                        ("g1_step", "presets/g1.yaml", 0.18, 0.02)])
def test_a_shipped_model_of_another_robot_agrees_with_its_true_f(name, preset, width, clear):
    """#14: the card names the robot, its model's source, its URDF's hash (the URDF blink loads today) and its leg IK;
    on steps walked here by that robot with its preset it answers what f says away from the frontier (|f| above
    ``clear``: G1's ankle roll range caps its f at about 0.04)."""
    from pathlib import Path

    from pipeline import params as params_mod
    from pipeline.model import release_folder, release_model
    from pipeline.oracle.feasibility import evaluate
    from pipeline.robot.model import load_robot

    model = release_model(name)
    card = json.loads((release_folder(name) / "model_card.json").read_text())
    robot = load_robot(card["robot"])
    assert card["robot_model"]["urdf_sha256"] == robot.urdf_sha256
    assert card["robot_model"]["source"] == robot.source and card["training"]["samples"] <= 100_000
    recorded = card["robot_model"].get("leg_ik", "closed-form" if robot.leg_ik == "closed-form" else "numeric-1")
    assert recorded == robot.leg_ik  # walked by the leg IK blink runs today (cards before the field: version 1)
    path = Path(__file__).resolve().parents[2] / preset
    steps = np.array([[0.0, width, xe, ye] for xe in (-0.2, -0.05, 0.05, 0.15, 0.25) for ye in (0.05, width, 0.3)])
    f = evaluate(steps, params_mod.gait_params(path), params_mod.oracle_params(path), card["robot"]).f
    away = np.abs(f) > clear
    assert away.sum() >= 8 and (f[away] > 0).any() and (f[away] < 0).any()
    np.testing.assert_array_equal(model.feasible(steps)[away], f[away] > 0)


def test_unknown_shipped_releases_are_a_clear_error():
    from pipeline.model import release_model

    with pytest.raises(ValueError, match="no shipped release named 'nope'.*talos_step"):
        release_model("nope")
    with pytest.raises(ValueError, match="no shipped version '9.9.9'"):
        release_model("talos_step", "9.9.9")


def test_staging_left_by_a_killed_publish_is_cleaned(tmp_path):
    """#13 item 7: a publish killed mid-way leaves .<version>.* behind; the next publish (under the lock) removes it."""
    model = _evaluator(tmp_path / "m.npz")
    left = tmp_path / "reg" / "step" / ".1.0.0.abc123"
    left.mkdir(parents=True)
    (left / "step.npz").write_bytes(b"half")
    folder = publish(model, None, tmp_path / "reg", "step", "1.0.0")
    assert not left.exists() and sorted(p.name for p in folder.parent.iterdir()) == ["1.0.0"]
