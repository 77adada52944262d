"""blink refine: the tree grown from samples with the real oracle, resumable bit for bit."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from pipeline.params import GaitParams, OracleParams, RefineParams, SampleParams
from pipeline.sampling import refinement
from pipeline.sampling.refinement import run_refinement
from pipeline.sampling.samples_file import ARRAYS, read_messages
from pipeline.sampling.tree_file import read_tree
from pipeline.sampling.uniform import run_sampling
from tests.conftest import edit_sealed, interrupt_leaves_no_process

REPO = Path(__file__).resolve().parents[2]
QUICK_GAIT = GaitParams(initial_rest=0.4, final_rest=0.4, single_support=0.6)


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    path = tmp_path_factory.mktemp("samples") / "samples.h5"
    run_sampling(SampleParams(budget=24, seed=3, chunk_size=8, jobs=1, out=str(path)), QUICK_GAIT, OracleParams())
    return path


def _refine_params(samples, out, **kw):
    base = dict(budget=20, batch=4, seed=2, samples=str(samples), out=str(out))
    base.update(kw)
    return RefineParams(**base)


def _same_tree(path_a, path_b):
    ia, na, sa = read_tree(path_a)
    ib, nb, sb = read_tree(path_b)
    assert ia == ib
    for k, a in na.arrays().items():
        np.testing.assert_array_equal(a, getattr(nb, k), err_msg=k)
    for k in ("id", "source", "round", *ARRAYS):
        np.testing.assert_array_equal(sa[k], sb[k], err_msg=k)
        assert sa[k].dtype == sb[k].dtype, k
    with h5py.File(path_a) as fa, h5py.File(path_b) as fb:  # read_tree leaves the messages out
        assert list(read_messages(fa["samples/messages"])) == list(read_messages(fb["samples/messages"]))


def test_refine_keeps_the_initial_samples_and_adds_the_budget(samples, tmp_path):
    summary = run_refinement(_refine_params(samples, tmp_path / "t.h5"), QUICK_GAIT, OracleParams())
    identity, nodes, s = read_tree(tmp_path / "t.h5")
    assert summary.total == 44 and s["x"].shape == (44, 4)
    assert s["source"].tolist() == [0] * 24 + [1] * 20
    assert s["round"][24:].tolist() == [r for r in range(5) for _ in range(4)]
    leaves = np.flatnonzero(nodes.split_dim < 0)
    vol = np.prod(nodes.upper[leaves] - nodes.lower[leaves], axis=1).sum()
    assert vol == pytest.approx(np.prod(nodes.upper[0] - nodes.lower[0]))
    assert not (tmp_path / "t.h5.journal").exists()


RULES = {"tree2010": {}, "straddle": {"rule": "straddle"},
         "active": {"rule": "active", "active_pool": 200, "active_min_batch": 4},
         "tree2010 lookahead": {"lookahead": True}}


@pytest.mark.parametrize("rule", list(RULES))
def test_crash_mid_run_then_resume_equals_uninterrupted(samples, tmp_path, monkeypatch, rule):
    settings = RULES[rule]
    run_refinement(_refine_params(samples, tmp_path / "clean.h5", **settings), QUICK_GAIT, OracleParams())
    real = refinement.submit_parallel
    calls = {"n": 0}

    def dies_on_third_round(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt("power loss")
        return real(*args, **kwargs)

    monkeypatch.setattr(refinement, "submit_parallel", dies_on_third_round)
    with pytest.raises(KeyboardInterrupt):
        run_refinement(_refine_params(samples, tmp_path / "crashed.h5", **settings), QUICK_GAIT, OracleParams())
    assert not (tmp_path / "crashed.h5").exists()
    # One round ahead, the third round is handed to f before the second is inserted: the second is lost with it.
    kept = 1 if settings.get("lookahead") else 2
    assert len(list((tmp_path / "crashed.h5.journal").glob("round_*.npz"))) == kept
    monkeypatch.setattr(refinement, "submit_parallel", real)
    summary = run_refinement(_refine_params(samples, tmp_path / "crashed.h5", **settings), QUICK_GAIT, OracleParams())
    assert summary.resumed_rounds == kept and summary.evaluated == 20 - 4 * kept
    _same_tree(tmp_path / "clean.h5", tmp_path / "crashed.h5")


def test_lookahead_gives_the_same_tree_whether_the_workers_answer_at_once_or_later(samples, tmp_path):
    """With one job f answers each round before the tree proposes the next; with two workers it answers later,
    while the tree proposes. The rule must not notice: the same tree, the same samples."""
    here, pool = tmp_path / "one.h5", tmp_path / "two.h5"
    run_refinement(_refine_params(samples, here, lookahead=True), QUICK_GAIT, OracleParams(), jobs=1)
    run_refinement(_refine_params(samples, pool, lookahead=True), QUICK_GAIT, OracleParams(), jobs=2)
    _same_tree(here, pool)
    plain = tmp_path / "plain.h5"
    run_refinement(_refine_params(samples, plain), QUICK_GAIT, OracleParams(), jobs=1)
    assert not np.array_equal(read_tree(plain)[2]["x"], read_tree(here)[2]["x"])  # another rule, other points


def test_refuses_other_settings(samples, tmp_path):
    run_refinement(_refine_params(samples, tmp_path / "t.h5"), QUICK_GAIT, OracleParams())
    before = (tmp_path / "t.h5").read_bytes()
    with pytest.raises(ValueError, match="other settings"):
        run_refinement(_refine_params(samples, tmp_path / "t.h5", seed=9), QUICK_GAIT, OracleParams())
    with pytest.raises(ValueError, match="other gait"):
        run_refinement(_refine_params(samples, tmp_path / "u.h5"), GaitParams(), OracleParams())
    assert (tmp_path / "t.h5").read_bytes() == before
    assert (
        run_refinement(_refine_params(samples, tmp_path / "t.h5"), QUICK_GAIT, OracleParams()).message
        == "already complete"
    )


def test_a_setting_the_rule_does_not_read_leaves_a_finished_run_complete(samples, tmp_path):
    """lookahead is the 2010 tree's, straddle_* the straddle rule's: toggling one that a run's rule ignores cannot
    change its tree, so the run stays complete; one its rule reads makes it another run."""
    path = tmp_path / "s.h5"
    run_refinement(_refine_params(samples, path, rule="straddle"), QUICK_GAIT, OracleParams())
    before = path.read_bytes()
    for ignored in ({"lookahead": True}, {"fps_margin": 0.3}, {"active_pool": 1000}):
        summary = run_refinement(_refine_params(samples, path, rule="straddle", **ignored), QUICK_GAIT,
                                 OracleParams())
        assert summary.message == "already complete", ignored
    with pytest.raises(ValueError, match="other settings"):
        run_refinement(_refine_params(samples, path, rule="straddle", straddle_neighbours=4), QUICK_GAIT,
                       OracleParams())
    assert path.read_bytes() == before
    plain = tmp_path / "t.h5"
    run_refinement(_refine_params(samples, plain), QUICK_GAIT, OracleParams())
    assert run_refinement(_refine_params(samples, plain, straddle_clip=0.5), QUICK_GAIT,
                          OracleParams()).message == "already complete"
    with pytest.raises(ValueError, match="other settings"):  # the 2010 tree reads lookahead
        run_refinement(_refine_params(samples, plain, lookahead=True), QUICK_GAIT, OracleParams())


_CHANGED = {"batch": 5, "rho_boost": 0.7, "candidates": 41, "fps_margin": 0.1, "lookahead": True,
            "straddle_candidates": 99, "straddle_neighbours": 4, "straddle_clip": 0.2, "active_pool": 999,
            "active_growth": 0.2, "active_min_batch": 9, "budget": 21, "k_max": 3, "seed": 7}


@pytest.mark.parametrize("rule", ["tree2010", "straddle", "active"])
def test_every_setting_a_rule_reads_makes_another_run(samples, tmp_path, rule):
    """RULE_SETTINGS pinned from the rules' own signatures: a setting a rule reads must change the run's identity
    (else a stale tree would be reused), one it does not must not."""
    import inspect

    from pipeline.params import RULE_SETTINGS
    from pipeline.sampling.active import active_refine
    from pipeline.sampling.straddle import straddle_refine
    from pipeline.sampling.tree import refine

    function = {"tree2010": refine, "straddle": straddle_refine, "active": active_refine}[rule]
    read = set(inspect.signature(function).parameters)
    own = set(RULE_SETTINGS[rule])
    prefix = {"straddle": "straddle_", "active": "active_"}.get(rule, "")
    # the rule's keyword names as RefineParams spells them: straddle's candidates is straddle_candidates, active's
    # pool active_pool; batch, and every name of the 2010 tree's, are spelled alike
    spelled = {k if k == "batch" or not prefix else prefix + k for k in read}
    assert own <= spelled and own == {k for k in _CHANGED if k in spelled and k not in ("budget", "k_max", "seed")}
    base = dict(rule=rule, active_pool=1000, active_min_batch=4)
    path = tmp_path / "t.h5"
    run_refinement(_refine_params(samples, path, **base), QUICK_GAIT, OracleParams())
    for key, value in _CHANGED.items():
        changed = _refine_params(samples, path, **{**base, key: value})
        if key in own or key in ("budget", "k_max", "seed"):
            with pytest.raises(ValueError, match="other settings"):
                run_refinement(changed, QUICK_GAIT, OracleParams())
        else:
            assert run_refinement(changed, QUICK_GAIT, OracleParams()).message == "already complete", key


def test_replace_stale_sets_the_old_tree_aside(samples, tmp_path):
    run_refinement(_refine_params(samples, tmp_path / "t.h5", budget=8), QUICK_GAIT, OracleParams())
    before = (tmp_path / "t.h5").read_bytes()
    summary = run_refinement(_refine_params(samples, tmp_path / "t.h5", budget=8, seed=9), QUICK_GAIT, OracleParams(),
                             replace_stale=True)
    assert "t.h5 of other settings kept as t.h5.stale.1" in summary.message and summary.evaluated == 8
    assert (tmp_path / "t.h5.stale.1").read_bytes() == before
    run_refinement(_refine_params(samples, tmp_path / "u.h5", budget=8, seed=9), QUICK_GAIT, OracleParams())
    _same_tree(tmp_path / "t.h5", tmp_path / "u.h5")


def test_refuses_samples_of_other_oracle_settings(samples, tmp_path):
    """#13 item 4: one tree must not hold two meanings of f."""
    with pytest.raises(ValueError, match=r"other \[oracle\] settings \(collision_safety\)"):
        run_refinement(_refine_params(samples, tmp_path / "t.h5"), QUICK_GAIT, OracleParams(collision_safety=0.03))
    assert not (tmp_path / "t.h5").exists() and not (tmp_path / "t.h5.journal").exists()


def test_samples_of_another_version_of_f_are_refused(samples, tmp_path):
    """#13: the identity carries the code version of f (pipeline.oracle.feasibility.F_VERSION)."""
    import json

    from pipeline.oracle.feasibility import F_VERSION

    old = tmp_path / "old.h5"
    old.write_bytes(samples.read_bytes())
    with edit_sealed(old) as f:
        identity = json.loads(f.attrs["identity"])
        assert identity["f_version"] == F_VERSION
        f.attrs["identity"] = json.dumps({**identity, "f_version": F_VERSION + 1}, sort_keys=True)
    with pytest.raises(ValueError, match=f"made by version {F_VERSION + 1} of f, this blink computes version"):
        run_refinement(_refine_params(old, tmp_path / "t.h5"), QUICK_GAIT, OracleParams())
    with pytest.raises(ValueError, match="f_version"):
        run_sampling(SampleParams(budget=28, seed=3, chunk_size=8, jobs=1, out=str(old)), QUICK_GAIT, OracleParams())


def test_samples_that_predate_the_f_version_are_version_1(samples, tmp_path, monkeypatch):
    import json

    old = tmp_path / "old.h5"
    old.write_bytes(samples.read_bytes())
    with edit_sealed(old) as f:
        identity = json.loads(f.attrs["identity"])
        del identity["f_version"]
        f.attrs["identity"] = json.dumps(identity, sort_keys=True)
    run_refinement(_refine_params(old, tmp_path / "t.h5", budget=4), QUICK_GAIT, OracleParams())  # version 1 = now
    monkeypatch.setattr(refinement, "F_VERSION", 2)
    with pytest.raises(ValueError, match="made by version 1 of f, this blink computes version 2"):
        run_refinement(_refine_params(old, tmp_path / "u.h5", budget=4), QUICK_GAIT, OracleParams())


def test_bad_refine_params(samples, tmp_path):
    for kw, needle in ((dict(budget=0), "budget"), (dict(rho_boost=-0.1), "rho_boost"), (dict(batch=0), "batch"),
                       (dict(rule="gp"), "rule"), (dict(straddle_clip=0.0), "straddle_clip"),
                       (dict(straddle_neighbours=0), "straddle_neighbours"), (dict(lookahead="yes"), "lookahead")):
        with pytest.raises(ValueError, match=needle):
            _refine_params(samples, tmp_path / "t.h5", **kw)
    with pytest.raises(ValueError, match="not a readable HDF5"):
        run_refinement(_refine_params(tmp_path / "missing.h5", tmp_path / "t.h5"), QUICK_GAIT, OracleParams())
    for jobs in (-5, 0, 2.5):  # #13 item 7: refine --jobs -5 was accepted
        with pytest.raises(ValueError, match="jobs must be a positive integer"):
            run_refinement(_refine_params(samples, tmp_path / "t.h5"), QUICK_GAIT, OracleParams(), jobs=jobs)


@pytest.mark.slow
def test_sigkill_mid_refine_then_resume(samples, tmp_path):
    params = tmp_path / "params.yaml"

    def write(out):
        params.write_text(
            "gait: {initial_rest: 0.4, final_rest: 0.4, single_support: 0.6}\n"
            f"sample: {{jobs: 2}}\nrefine: {{budget: 40, batch: 4, seed: 2, samples: {samples}, out: {out}}}\n"
        )
        return [sys.executable, "-m", "pipeline.cli", "refine", "--params", str(params)]

    env = {**os.environ, "PYTHONPATH": str(REPO)}
    killed = tmp_path / "killed.h5"
    proc = subprocess.Popen(write(killed), cwd=tmp_path, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal = tmp_path / "killed.h5.journal"
    deadline = time.time() + 240
    while time.time() < deadline and len(list(journal.glob("round_*.npz"))) < 3:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert 3 <= len(list(journal.glob("round_*.npz"))) < 10
    res = subprocess.run(write(killed), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    clean = tmp_path / "clean.h5"
    res = subprocess.run(write(clean), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    _same_tree(killed, clean)


@pytest.mark.slow
def test_sigterm_stops_the_refine_workers(samples, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("gait: {initial_rest: 0.4, final_rest: 0.4, single_support: 0.6}\n"
                      f"sample: {{jobs: 2}}\nrefine: {{budget: 100000, batch: 4, seed: 2, samples: {samples}, "
                      f"out: {tmp_path / 't.h5'}}}\n")
    cmd = [sys.executable, "-m", "pipeline.cli", "refine", "--params", str(params)]
    code = interrupt_leaves_no_process(cmd, REPO, tmp_path / "t.h5.journal", "round_*.npz", signal.SIGTERM)
    assert code == 128 + signal.SIGTERM


def test_a_tree_made_before_the_rule_setting_existed_is_still_complete(samples, tmp_path):
    # Files of blink 0.4 and earlier carry no refine.rule / straddle_* / active_* in their identity; they were made
    # with the 2010 tree, today's default, so a rerun with default settings must find them complete, untouched.
    import json


    path = tmp_path / "t.h5"
    run_refinement(_refine_params(samples, path), QUICK_GAIT, OracleParams())
    with edit_sealed(path, "r+") as f:
        identity = json.loads(f.attrs["identity"])
        identity["refine"] = {k: v for k, v in identity["refine"].items()
                              if k != "rule" and not k.startswith(("straddle_", "active_"))}
        f.attrs["identity"] = json.dumps(identity, sort_keys=True)
    before = path.read_bytes()
    assert run_refinement(_refine_params(samples, path), QUICK_GAIT, OracleParams()).message == "already complete"
    with pytest.raises(ValueError, match="other settings"):  # but not for another rule
        run_refinement(_refine_params(samples, path, rule="straddle"), QUICK_GAIT, OracleParams())
    assert path.read_bytes() == before


def test_samples_that_predate_the_leg_ik_and_robot_fields_are_talos_closed_form(samples, tmp_path):
    """Files made before samples recorded their robot or leg IK were Talos's, closed form: still refined, and still
    resumed by ``blink sample`` as the same run."""
    import json

    old = tmp_path / "old.h5"
    old.write_bytes(samples.read_bytes())
    with edit_sealed(old) as f:
        identity = json.loads(f.attrs["identity"])
        assert identity["leg_ik"] == "closed-form" and identity["robot"] == "talos"
        for key in ("leg_ik", "robot", "robot_sha256"):
            del identity[key]
        f.attrs["identity"] = json.dumps(identity, sort_keys=True)
    run_refinement(_refine_params(old, tmp_path / "t.h5", budget=4), QUICK_GAIT, OracleParams())
    summary = run_sampling(SampleParams(budget=24, seed=3, chunk_size=8, jobs=1, out=str(old)), QUICK_GAIT,
                           OracleParams())
    assert summary.evaluated == 0  # recognised as complete, not refused


def test_samples_of_another_leg_ik_are_refused(samples, tmp_path):
    """A samples file walked by another leg IK (a G1 file of numeric IK version 1, say) is not refined into a tree of
    this blink's f: refine checks the samples' description hash and leg IK against the robot's."""
    import json

    old = tmp_path / "old.h5"
    old.write_bytes(samples.read_bytes())
    with edit_sealed(old) as f:
        identity = json.loads(f.attrs["identity"])
        f.attrs["identity"] = json.dumps({**identity, "leg_ik": "numeric-1"}, sort_keys=True)
    with pytest.raises(ValueError, match="walked by leg IK numeric-1, this blink walks talos with closed-form"):
        run_refinement(_refine_params(old, tmp_path / "t.h5"), QUICK_GAIT, OracleParams())
    with pytest.raises(ValueError, match="leg_ik"):
        run_sampling(SampleParams(budget=28, seed=3, chunk_size=8, jobs=1, out=str(old)), QUICK_GAIT, OracleParams())
    with edit_sealed(old) as f:  # the leg IK right, the description's hash not
        f.attrs["identity"] = json.dumps({**identity, "robot_sha256": "0" * 64}, sort_keys=True)
    with pytest.raises(ValueError, match="another description"):
        run_refinement(_refine_params(old, tmp_path / "t.h5"), QUICK_GAIT, OracleParams())
    assert not (tmp_path / "t.h5").exists()
