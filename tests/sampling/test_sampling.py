"""Sampling: deterministic, extendable, refuses mixing, survives SIGKILL, same results on dask."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from pipeline.params import GaitParams, OracleParams, SampleParams
from pipeline.sampling.samples_file import ARRAYS, read_samples
from pipeline.sampling.uniform import SampleStore, chunk_steps, run_sampling
from tests.conftest import interrupt_leaves_no_process

REPO = Path(__file__).resolve().parents[2]
# A short gait keeps these tests fast; the oracle is the real one.
QUICK_GAIT = GaitParams(initial_rest=0.4, final_rest=0.4, single_support=0.6)


def _params(tmp_path, **kw):
    base = dict(budget=12, seed=7, chunk_size=4, jobs=1, out=str(tmp_path / "samples.h5"))
    base.update(kw)
    return SampleParams(**base)


def _same(a, b):
    for k in ("id", *ARRAYS):
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_chunk_steps_are_a_fixed_sequence():
    lo, hi = np.array([-1.0, 0, 0, 0]), np.array([1.0, 1, 1, 1])
    a = chunk_steps(3, 5, 8, lo, hi, 8)
    np.testing.assert_array_equal(chunk_steps(3, 5, 8, lo, hi, 3), a[:3])  # a partial chunk is a prefix
    assert not np.array_equal(chunk_steps(4, 5, 8, lo, hi, 8), a)
    assert np.all((a >= lo) & (a < hi))


def test_same_samples_whatever_the_jobs_and_extension(tmp_path):
    one = _params(tmp_path / "a")
    run_sampling(one, QUICK_GAIT, OracleParams())
    two = _params(tmp_path / "b", jobs=2, budget=6)
    run_sampling(two, QUICK_GAIT, OracleParams())
    summary = run_sampling(_params(tmp_path / "b", jobs=2), QUICK_GAIT, OracleParams())  # extend 6 -> 12
    assert summary.message == "extended" and summary.total == 12
    _, a = read_samples(one.out)
    _, b = read_samples(tmp_path / "b" / "samples.h5")
    _same(a, b)
    np.testing.assert_array_equal(a["id"], np.arange(12))
    assert not (tmp_path / "b" / "samples.h5.journal").exists()
    # Nothing to do: the file is left as it is.
    mtime = os.stat(one.out).st_mtime_ns
    assert run_sampling(one, QUICK_GAIT, OracleParams()).evaluated == 0
    assert os.stat(one.out).st_mtime_ns == mtime


def test_refuses_other_settings_and_leaves_data_untouched(tmp_path):
    p = _params(tmp_path, budget=4)
    run_sampling(p, QUICK_GAIT, OracleParams())
    before = Path(p.out).read_bytes()
    for other, needle in (
        (dict(seed=8), "seed: 7 -> 8"),
        (dict(lower=(-0.4, -0.05, -0.45, -0.05)), "lower"),
        (dict(chunk_size=2), "chunk_size"),
    ):
        with pytest.raises(ValueError, match=needle):
            run_sampling(_params(tmp_path, budget=4, **other), QUICK_GAIT, OracleParams())
    with pytest.raises(ValueError, match="gait.single_support"):
        run_sampling(p, GaitParams(), OracleParams())
    assert Path(p.out).read_bytes() == before


def test_an_edited_robot_description_is_not_mixed_into_its_earlier_samples(tmp_path):
    """#14: the samples file records a hash of the description (and URDF); edit the description, and resuming the
    same file under the same robot path is refused, the file untouched."""
    from pipeline.robot.description import DESCRIPTIONS_DIR

    robot = tmp_path / "talos_copy.yaml"
    robot.write_text((DESCRIPTIONS_DIR / "talos.yaml").read_text())
    p = _params(tmp_path, budget=4)
    run_sampling(p, QUICK_GAIT, OracleParams(), robot=str(robot))
    before = Path(p.out).read_bytes()
    robot.write_text(robot.read_text().replace("  x: [-0.108, 0.097]", "  x: [-0.1, 0.097]"))
    with pytest.raises(ValueError, match="robot_sha256"):
        run_sampling(_params(tmp_path, budget=8), QUICK_GAIT, OracleParams(), robot=str(robot))
    assert Path(p.out).read_bytes() == before


def test_replace_stale_sets_the_old_file_aside_and_starts_over(tmp_path):
    """What the DVC stages do (``--replace-stale``): the file of seed 7 is kept as samples.h5.stale.1 byte for byte,
    and the new file is the one a fresh run with seed 8 makes."""
    run_sampling(_params(tmp_path, budget=4), QUICK_GAIT, OracleParams())
    before = Path(tmp_path / "samples.h5").read_bytes()
    summary = run_sampling(_params(tmp_path, budget=4, seed=8), QUICK_GAIT, OracleParams(), replace_stale=True)
    assert "kept as samples.h5.stale.1" in summary.message and summary.evaluated == 4
    assert (tmp_path / "samples.h5.stale.1").read_bytes() == before
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    run_sampling(_params(fresh, budget=4, seed=8), QUICK_GAIT, OracleParams())
    _same(read_samples(tmp_path / "samples.h5")[1], read_samples(fresh / "samples.h5")[1])
    again = run_sampling(_params(tmp_path, budget=4, seed=7), QUICK_GAIT, OracleParams(), replace_stale=True)
    assert "kept as samples.h5.stale.2" in again.message  # never overwrites an earlier stale copy


def test_replace_stale_with_a_smaller_budget_keeps_the_prefix(tmp_path):
    """Under DVC a smaller budget must give the file of that budget (the sequence's prefix), not the larger one."""
    run_sampling(_params(tmp_path, budget=8), QUICK_GAIT, OracleParams())
    _, full = read_samples(tmp_path / "samples.h5")
    assert "more than the budget" in run_sampling(_params(tmp_path, budget=4), QUICK_GAIT, OracleParams()).message
    summary = run_sampling(_params(tmp_path, budget=4), QUICK_GAIT, OracleParams(), replace_stale=True)
    assert summary.total == 4 and summary.evaluated == 0 and "kept as samples.h5.stale.1" in summary.message
    _, prefix = read_samples(tmp_path / "samples.h5")
    _same(prefix, {k: v[:4] for k, v in full.items()})
    assert read_samples(tmp_path / "samples.h5.stale.1")[1]["id"].size == 8


def test_foreign_or_broken_file_is_refused(tmp_path):
    p = _params(tmp_path, budget=4)
    Path(p.out).write_bytes(b"garbage")
    with pytest.raises(ValueError, match="not a readable HDF5 file"):
        run_sampling(p, QUICK_GAIT, OracleParams())
    assert Path(p.out).read_bytes() == b"garbage"
    with h5py.File(p.out, "w") as f:
        f["x"] = np.zeros((3, 4))
    with pytest.raises(ValueError, match="not a blink samples file"):
        run_sampling(p, QUICK_GAIT, OracleParams())


def test_bad_sample_params(tmp_path):
    for kw, needle in ((dict(budget=0), "budget"), (dict(budget=2.5), "budget"),
                       (dict(lower=(0, 0, 0, 1), upper=(1, 1, 1, 1)), "dimension 3"),
                       (dict(lower=(0, 0, 0), upper=(1, 1, 1, 1)), "same length"),
                       (dict(lower=(0, 0, 0, 0)), "both lower and upper"), (dict(seed=-1), "seed")):
        with pytest.raises(ValueError, match=needle):
            _params(tmp_path, **kw)


def _sample_cmd(tmp_path, out):
    params = tmp_path / "params.yaml"
    params.write_text(
        "gait: {initial_rest: 0.4, final_rest: 0.4, single_support: 0.6}\n"
        f"sample: {{budget: 48, seed: 11, chunk_size: 4, jobs: 2, out: {out}}}\n"
    )
    return [sys.executable, "-m", "pipeline.cli", "sample", "--params", str(params)]


@pytest.mark.slow
def test_sigkill_mid_run_then_resume_gives_the_uninterrupted_dataset(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    killed_out = tmp_path / "killed.h5"
    store = SampleStore(killed_out)
    proc = subprocess.Popen(_sample_cmd(tmp_path, killed_out), cwd=tmp_path, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while time.time() < deadline and len(list(store.journal.glob("chunk_*.h5"))) < 3:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its workers, mid-run
    proc.wait()
    done_before = len(list(store.journal.glob("chunk_*.h5")))
    assert 3 <= done_before < 12, "the kill must land mid-run"
    assert not killed_out.exists()
    rerun = subprocess.run(
        _sample_cmd(tmp_path, killed_out), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert rerun.returncode == 0, rerun.stderr
    assert "chunks resumed" in rerun.stdout

    clean_out = tmp_path / "clean.h5"
    clean = subprocess.run(
        _sample_cmd(tmp_path, clean_out), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert clean.returncode == 0, clean.stderr
    _, a = read_samples(killed_out)
    _, b = read_samples(clean_out)
    _same(a, b)
    assert a["id"].tolist() == list(range(48))  # no duplicates, no gaps


@pytest.mark.slow
@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 128 + signal.SIGTERM), (signal.SIGINT, 130)])
def test_sigterm_or_ctrl_c_stops_the_workers(tmp_path, signum, code):
    out = tmp_path / "x.h5"
    cmd = [sys.executable, "-m", "pipeline.cli", "sample", "--budget", "100000", "--jobs", "2", "--chunk-size", "4",
           "--seed", "5", "--out", str(out)]
    assert interrupt_leaves_no_process(cmd, REPO, SampleStore(out).journal, "chunk_*.h5", signum) == code
    assert not out.exists()  # interrupted: the journal keeps the finished chunks, no partial output


@pytest.mark.slow
def test_a_second_sampler_on_the_same_output_is_refused_naming_the_first(tmp_path):
    """#13 item 1: with seed 1 against a running seed-0 sampler it used to resume the other's chunks."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    out = tmp_path / "x.h5"

    def cmd(seed, budget):
        return [sys.executable, "-m", "pipeline.cli", "sample", "--budget", str(budget), "--jobs", "1",
                "--chunk-size", "4", "--seed", str(seed), "--out", str(out)]

    first = subprocess.Popen(cmd(0, 100000), cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 240
        while time.time() < deadline and not list(SampleStore(out).journal.glob("chunk_*.h5")):
            time.sleep(0.05)
        second = subprocess.run(cmd(1, 64), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
        assert second.returncode == 2
        assert second.stderr.strip().splitlines() == [
            f"error: {out} is being written by another process (PID {first.pid}): wait for it to finish or stop it"]
    finally:
        first.kill()
        first.wait()
    done = subprocess.run(cmd(0, 8), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr  # the killed holder's lock is taken over


@pytest.mark.slow
def test_dask_backend_gives_the_local_results(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    local = _params(tmp_path / "local", budget=8)
    run_sampling(local, QUICK_GAIT, OracleParams())
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = _params(tmp_path / "dask", budget=8)
        run_sampling(remote, QUICK_GAIT, OracleParams(), backend="dask", scheduler=cluster.scheduler_address)
    _same(read_samples(local.out)[1], read_samples(remote.out)[1])


def test_dask_backend_errors(tmp_path):
    pytest.importorskip("dask.distributed")
    with pytest.raises(ValueError, match="--scheduler"):
        run_sampling(_params(tmp_path, budget=4), QUICK_GAIT, OracleParams(), backend="dask")
    with pytest.raises(ValueError, match="unknown backend"):
        run_sampling(_params(tmp_path, budget=4), QUICK_GAIT, OracleParams(), backend="mpi")
    assert list(tmp_path.iterdir()) == []  # refused before anything was written
