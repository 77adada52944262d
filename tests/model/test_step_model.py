"""The step-model recipe on an analytic frontier: selection table, conservative point, small-data fallbacks."""

import numpy as np
import pytest

from pipeline.model.step_model import CLIP, fit_step_model

LOWER, UPPER = np.array([-0.45, -0.05, -0.45, -0.05]), np.array([0.45, 0.55, 0.45, 0.55])


def _f(x):  # landings within 0.3 m of the swing hip, away from the support foot
    return np.minimum(0.3 - np.hypot(x[:, 2], x[:, 3] - 0.085), x[:, 3] - 0.08)


def test_recipe_on_an_analytic_frontier():
    x = np.random.default_rng(0).uniform(LOWER, UPPER, (4000, 4))
    model = fit_step_model(x, _f(x), LOWER, UPPER, hip_offset=0.085, learning_rates=(0.1, 0.2),
                           max_leaf_nodes=(15, 31), probes=64, max_leaves=3000)
    assert len(model.cross_validation) == 4
    assert model.setting in [{k: r[k] for k in ("learning_rate", "max_leaf_nodes", "max_depth")}
                             for r in model.cross_validation]
    best = max(r["f1"] for r in model.cross_validation)
    assert next(r for r in model.cross_validation
                if r["learning_rate"] == model.setting["learning_rate"]
                and r["max_leaf_nodes"] == model.setting["max_leaf_nodes"])["f1"] == best
    if np.isfinite(model.conservative_threshold):  # it qualified on the out-of-fold values: check the claim there
        held = model.held_out_conservative
        assert held["precision"]["value"] >= 0.999
    assert 0 < model.tree.exact_volume < 0.5


def test_one_feasible_sample_fits_without_cross_validation_and_none_is_an_error():
    x = np.random.default_rng(1).uniform(LOWER, UPPER, (60, 4))
    f = -np.ones(60)
    f[7] = 0.1
    model = fit_step_model(x, f, LOWER, UPPER, hip_offset=0.085, probes=32, max_leaves=200)
    assert model.cross_validation == [] and model.conservative_threshold == np.inf
    with pytest.raises(ValueError, match="only feasible or only infeasible"):
        fit_step_model(x, -np.ones(60), LOWER, UPPER, hip_offset=0.085)


def test_a_classifier_that_learned_nothing_is_announced_before_the_gate():
    # Three feasible steps scattered among 57 infeasible ones: a tree leaf needs 20 samples (scikit-learn's
    # min_samples_leaf), so no fold can carve one out and no held-out feasible step is recognised (F1 0). One
    # feasible step: too few to cross-validate. A learnable frontier (3 000 samples): no notice.
    x = np.random.default_rng(2).uniform(LOWER, UPPER, (60, 4))
    for feasible, says in (([3, 30, 51], "recognised no held-out feasible step"), ([7], "too few to cross-validate")):
        f = -np.ones(60)
        f[feasible] = 0.1
        told = []
        fit_step_model(x, f, LOWER, UPPER, hip_offset=0.085, learning_rates=(0.1,), max_leaf_nodes=(15,), probes=16,
                       max_leaves=100, notice=told.append)
        assert len(told) == 1 and says in told[0] and f"{len(feasible)} feasible of 60" in told[0]
    x = np.random.default_rng(3).uniform(LOWER, UPPER, (3000, 4))
    told = []
    fit_step_model(x, _f(x), LOWER, UPPER, hip_offset=0.085, learning_rates=(0.2,), max_leaf_nodes=(15,), probes=16,
                   max_leaves=200, notice=told.append)
    assert told == []


def test_a_large_batch_split_over_the_cores_answers_as_small_batches(tmp_path):
    # Batches of at least PARALLEL_MIN steps run on every core (numba.prange over chunks): same answers, exact leaves
    # (boosted trees) included, as the one-core kernel on batches of 1 000.
    from pipeline.model.evaluator import PARALLEL_MIN, Evaluator, write_evaluator

    x = np.random.default_rng(1).uniform(LOWER, UPPER, (3000, 4))
    model = fit_step_model(x, _f(x), LOWER, UPPER, hip_offset=0.085, learning_rates=(0.2,), max_leaf_nodes=(15,),
                           probes=32, max_leaves=500)
    path = tmp_path / "m.npz"
    write_evaluator(path, model.evaluator_arrays(LOWER, UPPER), {"dim": 4, "threshold": 0.0, **model.header(0.085)})
    ev = Evaluator.load(path)
    big = np.random.default_rng(2).uniform(LOWER - 0.01, UPPER, (PARALLEL_MIN + 1234, 4))
    small = np.concatenate([ev.predict(big[i: i + 1000]) for i in range(0, big.shape[0], 1000)])
    together = ev.predict(big)
    np.testing.assert_array_equal(together, small)
    assert np.isneginf(together).any() and (np.abs(together[np.isfinite(together)]) < CLIP).any()  # exact leaves ran


def _gate_leaf(tree, x):
    """The gate node each row of x ends in, descended here from its split arrays (x >= split goes right)."""
    node = np.zeros(x.shape[0], dtype=np.int64)
    while True:
        inner = tree.children[node, 0] >= 0
        if not inner.any():
            return node
        i = np.flatnonzero(inner)
        right = x[i, tree.split_dim[node[i]]] >= tree.split_value[node[i]]
        node[i] = tree.children[node[i], right.astype(np.int64)]


TURN_LOWER = np.array([-0.45, -0.05, -0.4, -0.45, -0.05, -0.4])
TURN_UPPER = np.array([0.45, 0.55, 0.4, 0.45, 0.55, 0.4])


def _f_turning(x):  # the landing toe (0.1 m ahead along the turned sole) must stay out of the support sole's strip
    toe_y = x[:, 4] + 0.1 * np.sin(x[:, 5])
    return np.minimum(0.3 - np.hypot(x[:, 3], x[:, 4] - 0.085), toe_y - 0.08)


def test_a_turning_step_model_answers_its_classifier_and_refuses_steps_without_yaw(tmp_path):
    from pipeline.model.ensemble import decision_function
    from pipeline.model.evaluator import Evaluator, write_evaluator
    from pipeline.model.features import step_features

    x = np.random.default_rng(3).uniform(TURN_LOWER, TURN_UPPER, (4000, 6))
    model = fit_step_model(x, _f_turning(x), TURN_LOWER, TURN_UPPER, hip_offset=0.085, learning_rates=(0.2,),
                           max_leaf_nodes=(15,), probes=32, max_leaves=2000)
    path = tmp_path / "turning.npz"
    write_evaluator(path, model.evaluator_arrays(TURN_LOWER, TURN_UPPER),
                    {"dim": 6, "threshold": 0.0, **model.header(0.085)})
    ev = Evaluator.load(path)
    test = np.random.default_rng(4).uniform(TURN_LOWER, TURN_UPPER, (20000, 6))
    got = ev.predict(test)
    trees = np.clip(decision_function(model.ensemble, step_features(test, 0.085)), -CLIP, CLIP)
    leaf = model.tree.leaf_row[_gate_leaf(model.tree, test)]
    exact = model.tree.exact[leaf]  # where the gate asks the trees: their clipped log-odds, to the bit
    assert exact.any() and not exact.all()
    np.testing.assert_array_equal(got[exact], trees[exact])
    assert np.mean((got > 0) == (_f_turning(test) > 0)) > 0.95
    assert ev.predict(test[0]) == got[0]  # one query, the single-query path
    with pytest.raises(ValueError, match="6 coordinates"):
        ev.predict(test[0, [0, 1, 3, 4]])
