"""The whole footstep pipeline, sample -> refine -> fit -> export -> evaluate -> publish, run by `dvc repro`."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.model.evaluator import Evaluator
from pipeline.model.registry import load_release
from pipeline.params import model_params
from tests.conftest import tiny_params

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_dvc_repro_runs_the_chain_on_a_tiny_preset(tmp_path):
    bin_dir = Path(sys.executable).parent
    dvc = shutil.which("dvc", path=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}")
    if dvc is None:
        pytest.skip("dvc is not installed (it is in the test extra)")
    work = tmp_path / "project"
    work.mkdir()
    for name in ("pipeline", "stages"):
        shutil.copytree(REPO / name, work / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "dvc.yaml", work / "dvc.yaml")
    (work / "params.yaml").write_text(tiny_params((REPO / "params.yaml").read_text()))
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}", "PYTHONPATH": str(work)}
    for cmd in (["git", "init", "-q"], [dvc, "init", "-q"]):
        assert subprocess.run(cmd, cwd=work, env=env, capture_output=True).returncode == 0, cmd
    res = subprocess.run([dvc, "repro"], cwd=work, env=env, capture_output=True, text=True, timeout=1200)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]

    metrics = json.loads((work / "reports/metrics.json").read_text())
    assert metrics["test_samples"] == 24 and metrics["training_samples"] == 72
    for key in ("accuracy", "precision", "npv", "recall"):
        assert key in metrics["model"] and key in metrics["baseline_svc_uniform"]
    assert metrics["latency"]["single_query_us"] > 0
    ev = Evaluator.load(work / "models/talos_step.npz")
    version = model_params(work / "params.yaml").version
    assert load_release(work / "models/registry", "talos_step", version).checksum == ev.checksum
    mpc = json.loads((work / "reports/mpc/summary.json").read_text())
    assert set(mpc) == {"straight", "straight_push", "turning", "turning_push", "lateral", "start_stop"}
    assert mpc["straight"]["solvers"]["pldp_exact"]["max_objective_gap"] < 1e-8
    for figure in (
        "f_slice.png",
        "tree_slice.png",
        "tree_analytic.png",
        "precision_recall.png",
        "gait/default_step.png",
        "mpc/fig5_time_per_qp_straight.png",
        "mpc/fig6_active_turning_push.png",
    ):
        assert (work / "reports" / figure).stat().st_size > 0, figure

    again = subprocess.run([dvc, "repro"], cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stdout[-2000:] + again.stderr[-2000:]
    assert "didn't change" in again.stdout or "up to date" in again.stdout.lower()
