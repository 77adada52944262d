"""The compact evaluator: same answers as the reference, bad files and bad queries, each with one clear error."""

import json
import zipfile

import numpy as np
import pytest

from pipeline.model.evaluator import SCHEMA_VERSION, Evaluator, EvaluatorFileError, write_evaluator
from pipeline.model.leaf_models import evaluator_arrays, fit_leaf_models, predict
from pipeline.sampling import analytic
from pipeline.sampling.tree import refine

LOWER, UPPER = np.array([-0.4, 0.0, -0.4, 0.0]), np.array([0.4, 0.5, 0.4, 0.5])


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    ball = analytic.ball(4)

    def f(x):
        return ball((x - LOWER) / (UPPER - LOWER))

    tree = refine(f, LOWER, UPPER, 1500, batch=16, seed=2)
    nodes = tree.node_arrays()
    models = fit_leaf_models(nodes, tree.X, tree.y)
    path = tmp_path_factory.mktemp("model") / "m.npz"
    write_evaluator(path, evaluator_arrays(models, nodes), {"dim": 4, "threshold": 0.0, "variant": "lsq"})
    return path, models, nodes


def test_same_answers_as_the_reference_implementation(fitted):
    path, models, nodes = fitted
    ev = Evaluator.load(path)
    X = LOWER + (UPPER - LOWER) * np.random.default_rng(0).random((5000, 4))
    np.testing.assert_allclose(ev.predict(X), predict(models, nodes, X), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(ev.feasible(X), predict(models, nodes, X) > 0)
    one = X[7]
    assert isinstance(ev.predict(one), float) and ev.predict(one) == pytest.approx(predict(models, nodes, X[7:8])[0])
    assert isinstance(ev.feasible(list(one)), (bool, np.bool_))


def test_outside_the_box_is_infeasible(fitted):
    ev = Evaluator.load(fitted[0])
    outside = np.array([[0.41, 0.2, 0.0, 0.2], [0.0, 0.2, 0.0, -0.01]])
    assert np.all(ev.predict(outside) == -np.inf)
    assert not ev.feasible(outside).any()


@pytest.mark.parametrize("bad, needle", [
    ([0.0, 0.2, 0.0], "4 coordinates"),
    (np.zeros((3, 5)), "4 coordinates"),
    ([0.0, np.nan, 0.0, 0.2], "finite"),
    ([[0.0, 0.2, 0.0, 0.2], [np.inf, 0.2, 0.0, 0.2]], "finite"),
    ("abcd", "numbers"),
])
def test_bad_queries(fitted, bad, needle):
    with pytest.raises(ValueError, match=needle):
        Evaluator.load(fitted[0]).predict(bad)


def test_corrupted_truncated_foreign_and_tampered_files(fitted, tmp_path):
    good = fitted[0].read_bytes()
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good[: len(good) // 2])
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"\x00" * 1000)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, weights=np.zeros(3))
    text = tmp_path / "notes.npz"
    text.write_text("a text file\n")  # numpy's own message would speak of pickles and allow_pickle=
    for path, needle in ((truncated, "corrupted or truncated"), (garbage, r"not a numpy \.npz archive"),
                         (text, r"not a blink evaluator \(not a numpy \.npz archive\)$"),
                         (foreign, "not a blink evaluator"), (tmp_path / "missing.npz", "no such")):
        with pytest.raises(EvaluatorFileError, match=needle):
            Evaluator.load(path)

    # Tampered coefficients: the checksum catches it.
    with np.load(fitted[0]) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["coef"] = arrays["coef"].copy()
    arrays["coef"][0, 0] += 1.0
    tampered = tmp_path / "tampered.npz"
    np.savez(tampered, **arrays)
    with pytest.raises(EvaluatorFileError, match="checksum mismatch"):
        Evaluator.load(tampered)

    # A newer schema version: refused by name, before the checksum.
    header = json.loads(arrays["header"].tobytes())
    header["schema_version"] = SCHEMA_VERSION + 1
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    newer = tmp_path / "newer.npz"
    np.savez(newer, **arrays)
    with pytest.raises(EvaluatorFileError, match=f"schema version {SCHEMA_VERSION + 1}"):
        Evaluator.load(newer)
    assert zipfile.is_zipfile(fitted[0])


def test_write_is_deterministic(fitted, tmp_path):
    path, models, nodes = fitted
    again = tmp_path / "again.npz"
    write_evaluator(again, evaluator_arrays(models, nodes), {"dim": 4, "threshold": 0.0, "variant": "lsq"})
    assert Evaluator.load(again).checksum == Evaluator.load(path).checksum


def test_loading_a_model_needs_numpy_and_numba_only(fitted):
    """The README's promise: a fresh interpreter that loads an evaluator and queries it imports nothing but numpy,
    numba (and what numba itself imports to compile: its optional YAML config, scipy and cffi when installed),
    the standard library and ``pipeline``."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    code = (
        "import sys\n"
        "import numba, numpy\n"
        "numba.njit(lambda a: a.sum())(numpy.ones(2))  # what numba imports when it compiles\n"
        "before = set(sys.modules)\n"
        "from pipeline.model.evaluator import Evaluator\n"
        f"Evaluator.load({str(fitted[0])!r}).predict([0.0, 0.2, 0.1, 0.2])\n"
        "new = {m.split('.')[0] for m in set(sys.modules) - before}\n"
        "print('new:' + ','.join(sorted(new - set(sys.stdlib_module_names) - {'pipeline'})))\n"
        "print('heavy:' + ','.join(sorted({m.split('.')[0] for m in sys.modules}\n"
        "                                 & {'h5py', 'pinocchio', 'coal', 'sklearn', 'matplotlib'})))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], cwd=repo, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(repo)})
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["new:", "heavy:"]


def test_conservative_operating_point(fitted, tmp_path):
    """feasible(x, conservative=True) is f_hat > the header's conservative threshold; none: nothing accepted."""
    _, models, nodes = fitted
    X = LOWER + (UPPER - LOWER) * np.random.default_rng(4).random((5000, 4))
    reference = predict(models, nodes, X)
    path = tmp_path / "c.npz"
    write_evaluator(path, evaluator_arrays(models, nodes),
                    {"dim": 4, "threshold": 0.0, "conservative_threshold": 0.05, "variant": "lsq"})
    ev = Evaluator.load(path)
    np.testing.assert_array_equal(ev.feasible(X, conservative=True), reference > 0.05)
    assert 0 < ev.feasible(X, conservative=True).sum() < ev.feasible(X).sum()
    without = Evaluator.load(fitted[0])  # a model file without the field
    assert without.conservative_threshold == np.inf and not without.feasible(X, conservative=True).any()


def test_a_threshold_that_is_not_a_number_is_refused(fitted, tmp_path):
    _, models, nodes = fitted
    path = tmp_path / "bad.npz"
    write_evaluator(path, evaluator_arrays(models, nodes),
                    {"dim": 4, "threshold": 0.0, "conservative_threshold": "high", "variant": "lsq"})
    with pytest.raises(EvaluatorFileError, match="conservative_threshold"):
        Evaluator.load(path)


def test_a_version_1_file_still_loads_and_answers_the_same(fitted, tmp_path):
    import hashlib

    path, models, nodes = fitted
    with np.load(path) as npz:
        header = json.loads(npz["header"].tobytes())
        v1 = {k: npz[k] for k in ("split_dim", "split_value", "children", "leaf_row", "center", "inv_half_width",
                                  "coef", "lower", "upper")}
    header["schema_version"] = 1
    for key in ("ensemble_baseline", "hip_offset", "clip"):
        header.pop(key, None)
    header_bytes = json.dumps(header, sort_keys=True).encode()
    h = hashlib.sha256(header_bytes)  # the version-1 checksum, as documented: header, then each array in order
    for name, a in v1.items():
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    old = tmp_path / "v1.npz"
    np.savez(old, header=np.frombuffer(header_bytes, dtype=np.uint8), checksum=np.array(h.hexdigest()), **v1)
    X = LOWER + (UPPER - LOWER) * np.random.default_rng(4).random((2000, 4))
    np.testing.assert_array_equal(Evaluator.load(old).predict(X), Evaluator.load(path).predict(X))


def _rewritten(path, tmp_path, **changes):
    """The evaluator at ``path`` written again (valid checksum) with some arrays changed."""
    ev = Evaluator.load(path)
    arrays = {**ev.arrays(), **changes}
    out = tmp_path / "changed.npz"
    write_evaluator(out, arrays, {k: v for k, v in ev.header.items() if k not in ("schema", "schema_version")})
    return out


@pytest.mark.parametrize("change, needle", [
    (lambda a: {"children": np.where(a["children"] > 0, 0, a["children"])}, "point forward"),  # a descent loop
    (lambda a: {"leaf_row": np.where(a["children"][:, 0] < 0, a["coef"].shape[0] + 5, a["leaf_row"])},
     "leaf rows out of range"),
    (lambda a: {"lower": a["upper"] + 1.0}, "lower < upper"),
    (lambda a: {"coef": np.where(np.arange(a["coef"].size).reshape(a["coef"].shape) == 3, np.nan, a["coef"])},
     "non-finite leaf"),
    (lambda a: {"split_dim": np.where(a["children"][:, 0] >= 0, 7, a["split_dim"])}, "split dimensions"),
])
def test_a_consistent_checksum_does_not_make_a_broken_tree_load(fitted, tmp_path, change, needle):
    # Issue #13 item 3: such files used to spin forever, segfault or answer NaN once loaded.
    arrays = Evaluator.load(fitted[0]).arrays()
    with pytest.raises(EvaluatorFileError, match=needle):
        Evaluator.load(_rewritten(fitted[0], tmp_path, **change(arrays)))


def test_constant_leaves_answer_their_value_without_the_leaf_table(fitted, tmp_path):
    # Zero every non-constant coefficient: the file is then a piecewise-constant model, answered from the packed
    # node table; its answers must be the leaves' constants (computed here from the arrays directly).
    arrays = Evaluator.load(fitted[0]).arrays()
    coef = arrays["coef"].copy()
    coef[:, 1:] = 0.0
    ev = Evaluator.load(_rewritten(fitted[0], tmp_path, coef=coef))
    X = LOWER + (UPPER - LOWER) * np.random.default_rng(5).random((2000, 4))
    from pipeline.model.leaf_models import locate

    leaf = locate(arrays["split_dim"], arrays["split_value"], arrays["children"], X)
    np.testing.assert_array_equal(ev.predict(X), coef[arrays["leaf_row"][leaf], 0])
    assert ev.predict(X[3]) == coef[arrays["leaf_row"][leaf[3]], 0]


def test_gradient_matches_finite_differences_inside_each_leaf(fitted):
    """#16: Evaluator.gradient is exact for the leaf quadratics (checked against central differences wherever
    x +- h stays in x's leaf) and 0 outside the box."""
    from pipeline.model.leaf_models import locate

    path, _, nodes = fitted
    ev = Evaluator.load(path)
    x = LOWER + (UPPER - LOWER) * np.random.default_rng(4).random((3000, 4))
    g = ev.gradient(x)
    h = 1e-6
    leaf = locate(nodes.split_dim, nodes.split_value, nodes.children, x)
    for i in range(4):
        step = h * np.eye(4)[i]
        same = (locate(nodes.split_dim, nodes.split_value, nodes.children, x + step) == leaf) & (
            locate(nodes.split_dim, nodes.split_value, nodes.children, x - step) == leaf)
        fd = (ev.predict(x + step) - ev.predict(x - step)) / (2 * h)
        assert same.mean() > 0.99
        np.testing.assert_allclose(g[same, i], fd[same], rtol=1e-6, atol=1e-6)
    assert np.any(g != 0)
    assert np.array_equal(ev.gradient(x[0]), g[0]) and ev.gradient(x[0]).shape == (4,)
    assert np.all(ev.gradient([0.5, 0.2, 0.0, 0.2]) == 0)  # outside the box
    with pytest.raises(ValueError, match="finite"):
        ev.gradient([np.nan, 0.2, 0.0, 0.2])


def test_descents_from_the_jump_table_land_in_the_root_descents_leaf(fitted):
    """Batches and single queries start at a grid cell's node (pipeline.model.evaluator.jump_table). On points
    lying on the splits themselves, one float either side of them, and on the grid's cell boundaries, both give
    the same answer to the bit, and the leaf models' own (leaf_models.predict, a descent from the root)."""
    from pipeline.model.evaluator import JUMP_BITS
    from pipeline.model.leaf_models import locate

    path, models, nodes = fitted
    ev = Evaluator.load(path)
    rng = np.random.default_rng(11)
    inner = np.flatnonzero(nodes.children[:, 0] >= 0)
    side = 1 << (JUMP_BITS // 4)
    cuts = [(int(nodes.split_dim[i]), float(nodes.split_value[i])) for i in inner]
    cuts += [(dim, float(LOWER[dim] + c * (UPPER[dim] - LOWER[dim]) / side)) for dim in range(4)
             for c in range(side + 1)]
    rows = []
    for dim, value in cuts:
        for v in (np.nextafter(value, -np.inf), value, np.nextafter(value, np.inf)):
            x = LOWER + (UPPER - LOWER) * rng.random(4)
            x[dim] = min(max(v, LOWER[dim]), UPPER[dim])
            rows.append(x)
    X = np.array(rows)
    batch = ev.predict(X)
    single = np.array([ev.predict(x) for x in X])
    np.testing.assert_array_equal(batch, single)
    np.testing.assert_allclose(batch, predict(models, nodes, X), rtol=1e-12, atol=1e-12)
    assert np.unique(locate(nodes.split_dim, nodes.split_value, nodes.children, X)).size > 50  # many leaves


@pytest.mark.parametrize("name", ["talos_step", "talos_step_yaw"])
def test_a_release_answers_as_a_descent_from_the_root(name):
    # The reference descends the gate from its root (leaf_models.locate, numpy), answers a constant leaf with its
    # value and an exact leaf with the trees through the plain per-tree loop (ensemble.decision_function, itself
    # tested against scikit-learn): on split values, one float either side, the jump table's cell boundaries (4-D:
    # 16 per side, 6-D: 8) and random points, in batches and single queries.
    from pipeline.model import release_model
    from pipeline.model.ensemble import Ensemble, decision_function
    from pipeline.model.evaluator import JUMP_BITS
    from pipeline.model.features import n_features, step_features
    from pipeline.model.leaf_models import locate

    ev = release_model(name)
    a, d = ev.arrays(), ev.dim
    lower, upper = a["lower"], a["upper"]
    rng = np.random.default_rng(12)
    inner = np.flatnonzero(a["children"][:, 0] >= 0)
    side = 1 << (JUMP_BITS // d)
    cuts = [(int(a["split_dim"][i]), float(a["split_value"][i])) for i in rng.choice(inner, 600, replace=False)]
    cuts += [(k, float(lower[k] + c * (upper[k] - lower[k]) / side)) for k in range(d) for c in range(side + 1)]
    rows = [lower + (upper - lower) * rng.random(d) for _ in range(3000)]
    for k, value in cuts:
        for v in (np.nextafter(value, -np.inf), value, np.nextafter(value, np.inf)):
            x = lower + (upper - lower) * rng.random(d)
            x[k] = min(max(v, lower[k]), upper[k])
            rows.append(x)
    X = np.array(rows)
    leaf_row = a["leaf_row"][locate(a["split_dim"], a["split_value"], a["children"], X)]
    exact = a["leaf_exact"][leaf_row] != 0
    assert np.all(exact | np.all(a["coef"][leaf_row, 1:] == 0.0, axis=1))  # the releases: constants and trees
    ens = Ensemble(*(a[f"ens_{k}"] for k in ("feature", "threshold", "left", "right", "value", "roots")),
                   float(ev.header["ensemble_baseline"]), n_features(d))
    clip = float(ev.header["clip"])
    reference = a["coef"][leaf_row, 0].copy()
    reference[exact] = np.clip(decision_function(ens, step_features(X[exact], float(ev.header["hip_offset"]))),
                               -clip, clip)
    assert 0.05 < exact.mean() < 0.95
    np.testing.assert_allclose(ev.predict(X), reference, rtol=0, atol=1e-12)
    np.testing.assert_allclose([ev.predict(x) for x in X[::7]], reference[::7], rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["talos_step", "talos_step_yaw"])
def test_single_queries_and_the_compiled_entry_answer_the_batch_bit_for_bit(name):
    from pipeline.model import release_model
    from pipeline.model.evaluator import value_one

    ev = release_model(name)
    steps = np.random.default_rng(21).uniform(ev.lower - 0.02, ev.upper + 0.02, (3000, ev.dim))
    batch = ev.predict(steps)
    single = np.array([ev.predict(s) for s in steps])
    compiled = np.array([value_one(s, *ev.kernel) for s in steps])
    assert np.isin(batch, (-3.0, 3.0, -np.inf)).mean() < 0.97  # the trees answer a good share of them
    np.testing.assert_array_equal(single, batch)
    np.testing.assert_array_equal(compiled, batch)
    np.testing.assert_array_equal(ev.predict(steps[:5].tolist()), batch[:5])  # lists take the converting path
    assert ev.warm() is ev and np.array_equal(ev.predict(steps), batch)  # warming changes no answer


@pytest.mark.parametrize("name", ["talos_step", "talos_step_yaw"])
def test_the_packed_kernel_gives_back_the_evaluators_own_tables(name):
    """The three arrays of ``packed_kernel`` hold every table of ``kernel`` (views into them, nothing copied twice),
    checked against the tables built from the file's arrays again, independently of the packing."""
    from pipeline.model import release_model
    from pipeline.model.ensemble import Ensemble, self_looping
    from pipeline.model.evaluator import KERNEL_HEADER, jump_table, unpack_kernel

    ev = release_model(name)
    a = ev.arrays()
    gate = Evaluator._pack(a)
    table, depth = self_looping(Ensemble(*(a[f"ens_{k}"] for k in ("feature", "threshold", "left", "right", "value",
                                                                   "roots")), 0.0, 1))
    expected = (*gate, *jump_table(*gate[:3]), table, a["ens_value"], a["ens_roots"], depth,
                float(ev.header["ensemble_baseline"]), float(ev.header["hip_offset"]), float(ev.header["clip"]))
    for unpacked in (ev.kernel, unpack_kernel(*ev.packed_kernel)):
        assert len(unpacked) == len(expected)
        for got, want in zip(unpacked, expected):
            if isinstance(want, np.ndarray):
                assert got.dtype == want.dtype and got.flags.c_contiguous
                np.testing.assert_array_equal(got, want)
            else:
                assert got == want and type(got) is type(want)
    floats, ints, table = ev.packed_kernel
    assert np.shares_memory(ev.kernel[3], floats) and np.shares_memory(ev.kernel[1], ints)
    other_layout = ints.copy()  # what a stale compiled caller would meet after a change of the layout
    other_layout[KERNEL_HEADER - 1] += 1
    with pytest.raises(RuntimeError, match="stale numba cache"):
        unpack_kernel(floats, other_layout, table)
