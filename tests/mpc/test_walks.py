"""Walk files: recording, reading, one clear error per bad field, and files made by other tools."""

from dataclasses import fields, replace

import h5py
import numpy as np
import pytest

from pipeline.mpc.bench import quality, reference, run_solver, solver_functions
from pipeline.mpc.lmpc import LMPCParams
from pipeline.mpc.walks import Push, WalkSpec, read_walk, record_walk, write_walk
from tests.conftest import edit_sealed


@pytest.fixture(scope="module")
def walk_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("walks") / "w.h5"
    return record_walk(WalkSpec("short_push", "straight", Push(0.5, (0.0, 0.2)), duration=1.0), LMPCParams(), path)


def test_recorded_walk_has_every_field(walk_file):
    w = read_walk(walk_file)
    assert (w.K, w.n, w.m) == (50, 150, 150)
    for k in ("G", "D_index", "D_coef", "state", "time", "zmp", "plan", "reference_u", "reference_active"):
        assert getattr(w, k) is not None, k
    assert w.push == Push(0.5, (0.0, 0.2)) and w.plan_kind == "straight" and w.name == "short_push"
    assert w.lmpc == LMPCParams() and w.reference_solver == "quadprog"
    assert w.state.shape == (50, 3, 2) and w.D_index.shape == (50, 150, 2) and w.reference_active.dtype == np.int8
    # the state after the push tick carries the push
    assert w.state[25, 1, 1] - w.state[24, 1, 1] > 0.15


def test_written_walk_reads_back_field_for_field(walk_file, tmp_path):
    w = read_walk(walk_file)
    again = read_walk(write_walk(w, tmp_path / "again.h5"))
    for f in fields(w):
        a, b = getattr(w, f.name), getattr(again, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=f.name)
            assert a.dtype == b.dtype, f.name
        elif f.name == "plan":
            for k in ("start", "center", "yaw", "half_size", "velocity"):
                np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
        else:
            assert a == b, f.name
    with pytest.raises(ValueError, match="has no field 'G'"):
        write_walk(replace(w, G=None), tmp_path / "partial.h5")


def test_bad_lmpc_or_push_attribute(walk_file, tmp_path):
    bad = tmp_path / "attrs.h5"
    bad.write_bytes(walk_file.read_bytes())
    with edit_sealed(bad) as f:
        f.attrs["lmpc"] = '{"horizon": 75, "typo": 1}'
    with pytest.raises(ValueError, match="attribute 'lmpc' or 'push' is not valid"):
        read_walk(bad)


def _copy_with(walk_file, tmp_path, attrs=None, **changes):
    path = tmp_path / "bad.h5"
    with h5py.File(walk_file) as src, h5py.File(path, "w") as dst:
        for k in ("Q", "p", "A", "lb", "ub", *(k for k in changes if k not in ("Q", "p", "A", "lb", "ub"))):
            if k in changes and changes[k] is None:
                continue
            dst[k] = changes.get(k, src[k][...] if k in src else None)
        dst.attrs.update(attrs or {})
    return path


@pytest.mark.parametrize("change, needle", [
    (dict(A=None), "missing field 'A'"),
    (dict(Q=np.zeros((150, 149))), "field 'Q' must be square"),
    (dict(lb=np.zeros((50, 149))), "field 'lb' must be"),
    (dict(p=np.full((50, 150), np.nan)), "field 'p' has non-finite"),
    # #13 item 6: these ended in tracebacks or errors that named neither the file nor the field
    (dict(p=np.zeros((0, 150)), A=np.zeros((0, 150, 150)), lb=np.zeros((0, 150)), ub=np.zeros((0, 150))),
     "no QP in the file"),
    (dict(state=np.full((50, 3, 2), np.nan)), "bad.h5: field 'state' has non-finite values"),
    (dict(reference_u=np.zeros((50, 151))), r"bad.h5: field 'reference_u' must be \(50, 150\)"),
    (dict(Q=np.array([[b"a"] * 150] * 150)), "bad.h5: field 'Q' must hold numbers"),
    (dict(attrs={"lmpc": "{not json"}), "bad.h5: attribute 'lmpc' is not valid JSON"),
])
def test_bad_walk_files(walk_file, tmp_path, change, needle):
    with pytest.raises(ValueError, match=needle):
        read_walk(_copy_with(walk_file, tmp_path, **change))


def test_not_hdf5(tmp_path):
    bad = tmp_path / "x.h5"
    bad.write_text("hello")
    with pytest.raises(ValueError, match="not a readable HDF5"):
        read_walk(bad)


def test_the_bench_stage_on_a_file_with_only_the_required_fields(walk_file, tmp_path):
    """#13 item 6: the minimal layout ended in KeyError 'pldp_warm_2it' after the report, whose path the last line
    named wrongly (reports/mpc whatever --out said)."""
    from stages.bench_mpc import describe
    from stages.bench_mpc import run as bench

    path = tmp_path / "few.h5"
    full = read_walk(walk_file)
    with h5py.File(path, "w") as f:
        for k in ("Q", "p", "A", "lb", "ub"):
            f[k] = getattr(full, k) if k == "Q" else getattr(full, k)[:4]
    out = tmp_path / "report"
    text = describe(bench(None, walks=[path], out=out))
    assert text.startswith("few: quadprog") and text.endswith(f"wrote {out / 'summary.md'}")
    assert (out / "summary.md").is_file()
    with pytest.raises(ValueError, match="cannot write there"):
        bench(None, walks=[path], out=path / "inside_a_file")


def test_a_file_with_only_the_required_fields_is_benchmarked(walk_file, tmp_path):
    foreign = read_walk(_copy_with(walk_file, tmp_path))
    assert foreign.D_index is None and foreign.lmpc is None and foreign.name == "bad" and foreign.plan_kind == ""
    ref_u, ref_obj = reference(foreign)  # no stored reference: quadprog
    funcs = solver_functions(foreign)
    first = replace(foreign, p=foreign.p[:5], A=foreign.A[:5], lb=foreign.lb[:5], ub=foreign.ub[:5])
    for name in ("pldp_exact", "daqp", "quadprog"):
        run = run_solver(name, funcs[name], 5)
        q = quality(first, run, ref_u[:5], ref_obj[:5])
        assert np.all(np.abs(q.gap) < 1e-6), name


def test_repeated_timing_restores_the_warm_start_state(walk_file):
    """Best-of-repeats timing re-solves every QP from the same state: warm-started results are unchanged."""
    walk = read_walk(walk_file)
    once = run_solver("pldp_warm_2it", solver_functions(walk)["pldp_warm_2it"], walk.K, repeats=1)
    thrice = run_solver("pldp_warm_2it", solver_functions(walk)["pldp_warm_2it"], walk.K, repeats=3)
    np.testing.assert_array_equal(once.solutions, thrice.solutions)
    assert thrice.best_times is not None and np.all(thrice.best_times <= thrice.times)
    warm = solver_functions(walk)["proxqp_warm"]
    np.testing.assert_allclose(
        run_solver("proxqp_warm", warm, 10, repeats=2).solutions,
        run_solver("proxqp_warm", solver_functions(walk)["proxqp_warm"], 10).solutions,
        atol=1e-9,
    )


def test_closed_loop_with_the_exact_mode_reproduces_the_recorded_walk(walk_file):
    """The recorded walk was run with quadprog: PLDP's exact mode in the loop must retrace it (an independent
    solver), while the paper's 1-iteration mode departs from it after the push."""
    from pipeline.mpc.bench import closed_loop_drift

    walk = read_walk(walk_file)
    exact = closed_loop_drift(walk, max_iter=None, exact=True)
    assert exact.max_com_m < 1e-9 and exact.max_zmp_m < 1e-8
    assert exact.active_exact.max() > 0 and np.all(exact.active_diff == 0)  # quadprog's active sets, QP by QP
    one = closed_loop_drift(walk, max_iter=1)
    assert one.max_iter == 1 and one.max_zmp_m > 1e-6
    assert list(one.summary()) == ["max_iter", "max_com_m", "final_com_m", "max_zmp_m", "p95_zmp_m", "mean_zmp_m",
                                   "active_diff_min", "active_diff_max"]
    assert closed_loop_drift(replace(walk, lmpc=None)) is None


def test_walks_with_another_row_layout_fall_back_to_the_general_entry(walk_file):
    """The walk kernel assumes LMPC.qp's row layout; the same QPs with their rows permuted (a file from another
    tool) are solved by the general entry, and still exactly."""
    walk = read_walk(walk_file)
    perm = np.random.default_rng(0).permutation(walk.m)
    permuted = {key: getattr(walk, key)[:5, perm] for key in ("A", "lb", "ub", "D_index", "D_coef", "reference_active")}
    other = replace(walk, p=walk.p[:5], reference_u=walk.reference_u[:5],
                    reference_objective=walk.reference_objective[:5], **permuted)
    assert other.K == 5
    funcs = solver_functions(other)
    assert "pldp_warm" not in funcs  # no walk kernel: its warm start needs the layout
    run = run_solver("pldp_exact", funcs["pldp_exact"], 5)
    q = quality(other, run, other.reference_u, other.reference_objective)
    assert np.all(np.abs(q.gap) < 1e-8) and np.all(q.active_diff == 0)
