"""The whole pipeline run by `dvc repro` in a clone of this repository, as a user gets it (#19): the repository is
a DVC project, a second `dvc repro` does nothing, `dvc status` names the stages of a changed file, metrics, plots,
params, experiments and the default remote work."""

import csv
import io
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


def _clone(work: Path) -> None:
    """``git clone`` of this repository, with the working tree's uncommitted edits on top (none in CI)."""
    assert subprocess.run(["git", "clone", "-q", str(REPO), str(work)], capture_output=True).returncode == 0
    changed = set()
    for cmd in (["git", "diff", "--name-only", "HEAD"], ["git", "ls-files", "--others", "--exclude-standard"]):
        changed |= set(subprocess.run(cmd, cwd=REPO, capture_output=True, text=True).stdout.split())
    for rel in sorted(changed):
        if (REPO / rel).is_file():
            (work / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, work / rel)
    _reuse_numba_cache(work)


def _reuse_numba_cache(work: Path) -> None:
    """The repository's numba cache, for each module the clone holds byte for byte: the clone's source gets the
    repository's modification time and its ``__pycache__`` the compiled functions. Compiling them again in the
    clone's stage processes took ~3 of this test's ~5 minutes and tests nothing dvc does.

    Only a cache written entirely after the last edit of any source is reused: numba checks a function's own
    source but not its callees' in other files, so a cache file older than some source may hold that source's old
    code (CI starts from no cache, so its cache is always fresh; after a local edit, nothing is reused until the
    caches are rebuilt or cleared). A module that differs is compiled as usual."""
    sources = list(REPO.glob("pipeline/**/*.py"))
    caches = list(REPO.glob("pipeline/**/__pycache__/*.nb[ic]"))
    if not caches or min(c.stat().st_mtime for c in caches) <= max(s.stat().st_mtime for s in sources):
        return
    for source in sources:
        compiled = list(source.parent.glob(f"__pycache__/{source.stem}.*.nb[ic]"))
        twin = work / source.relative_to(REPO)
        if not compiled or not twin.is_file() or twin.read_bytes() != source.read_bytes():
            continue
        stat = source.stat()
        os.utime(twin, ns=(stat.st_atime_ns, stat.st_mtime_ns))
        (twin.parent / "__pycache__").mkdir(exist_ok=True)
        for cache_file in compiled:
            shutil.copy2(cache_file, twin.parent / "__pycache__" / cache_file.name)


@pytest.mark.slow
def test_dvc_repro_in_a_clone_of_the_repository(tmp_path):
    bin_dir = Path(sys.executable).parent
    dvc = shutil.which("dvc", path=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}")
    assert dvc is not None, "dvc is part of the test extra"
    work = tmp_path / "clone"
    _clone(work)
    assert (work / ".dvc" / "config").is_file(), "the repository must be a DVC project (.dvc/config committed)"
    (work / "params.yaml").write_text(tiny_params((REPO / "params.yaml").read_text()))
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}", "PYTHONPATH": str(work),
           "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@example.org", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@example.org"}

    def run(*cmd, timeout=1200):
        res = subprocess.run(list(cmd), cwd=work, env=env, capture_output=True, text=True, timeout=timeout)
        assert res.returncode == 0, f"{cmd}: {res.stdout[-3000:]}{res.stderr[-3000:]}"
        return res.stdout

    run("git", "commit", "-qam", "tiny preset")
    run(dvc, "repro")

    metrics = json.loads((work / "reports/metrics.json").read_text())
    assert metrics["test_samples"] == 24 and metrics["training_samples"] == 72
    for key in ("accuracy", "precision", "npv", "recall"):
        assert key in metrics["model"] and key in metrics["baseline_svc_uniform"]
    ev = Evaluator.load(work / "models/talos_step.npz")
    version = model_params(work / "params.yaml").version
    assert load_release(work / "models/registry", "talos_step", version).checksum == ev.checksum
    mpc = json.loads((work / "reports/mpc/summary.json").read_text())
    assert set(mpc) == {"straight", "straight_push", "turning", "turning_push", "lateral", "start_stop"}
    assert mpc["straight"]["solvers"]["pldp_exact"]["max_objective_gap"] < 1e-8
    for figure in ("f_slice.png", "yaw_slice.png", "tree_slice.png", "tree_analytic.png", "precision_recall.png",
                   "gait/default_step.png", "mpc/fig5_time_per_qp_straight.png", "mpc/fig6_active_turning_push.png"):
        assert (work / "reports" / figure).stat().st_size > 0, figure

    assert "Data and pipelines are up to date" in run(dvc, "repro")
    shown = run(dvc, "metrics", "show", "--json")
    assert "latency_us" in shown and "model_npv" in shown and "training_samples" in shown
    run(dvc, "plots", "show", "-o", "plots_html")
    assert "model_recall" in (work / "plots_html" / "index.html").read_text()
    run(dvc, "push")  # the default remote: a folder of the clone, ignored by git
    assert any((work / ".dvc-storage").rglob("*")) and ".dvc-storage" not in run("git", "status", "--short")

    # a file a stage imports: dvc names the stages that import it, not the others
    with open(work / "pipeline/mpc/pldp.py", "a") as fh:
        fh.write("\n# touched\n")
    status = run(dvc, "status")
    named = {line[:-1] for line in status.splitlines() if line.endswith(":") and not line.startswith((" ", "\t"))}
    assert named == {"record_walks", "bench_mpc"}, status
    run("git", "checkout", "pipeline/mpc/pldp.py")

    # an experiment on another budget (the samples are extended, the tree of other samples is set aside)
    run("git", "add", "dvc.lock", "reports/model_summary.json", "reports/learning_curve.json")
    run("git", "commit", "-qm", "tiny run")
    run(dvc, "exp", "run", "-S", "sample.budget=56")
    assert "sample.budget" in run(dvc, "params", "diff")
    rows = list(csv.DictReader(io.StringIO(run(dvc, "exp", "show", "--csv"))))
    budgets = {row["sample.budget"]: row for row in rows if row.get("sample.budget")}
    assert {"48", "56"} <= set(budgets)
    assert budgets["56"]["training_samples"] == "80" and budgets["48"]["training_samples"] == "72"
