"""The C99 header of an evaluator (#16): compiled with the system C compiler, it answers what the Python evaluator
answers, bit for bit, on the shipped release (constant and exact leaves) and on a leaf-model file (polynomials)."""

import shutil
import subprocess

import numpy as np
import pytest

from pipeline.model import release_model
from pipeline.model.c_export import c_header, write_c_header
from pipeline.model.evaluator import Evaluator, _predict, write_evaluator

DRIVER = r"""
#include <stdio.h>
#include "MODEL.h"
int main(int argc, char **argv)
{
    FILE *in, *out;
    double x[MODEL_DIM], row[3];
    if (argc != 3) return 2;
    in = fopen(argv[1], "rb");
    out = fopen(argv[2], "wb");
    if (!in || !out) return 1;
    while (fread(x, sizeof(double), MODEL_DIM, in) == MODEL_DIM) {
        row[0] = MODEL_f(x);
        row[1] = MODEL_feasible(x);
        row[2] = MODEL_feasible_conservative(x);
        fwrite(row, sizeof(double), 3, out);
    }
    fclose(in);
    fclose(out);
    return 0;
}
"""


def _compiled_answers(evaluator: Evaluator, steps: np.ndarray, folder, name: str) -> np.ndarray:
    cc = shutil.which("cc")
    assert cc is not None, "a C compiler (cc) is needed: .ci/run installs gcc"
    write_c_header(evaluator, folder / f"{name}.h")
    (folder / "driver.c").write_text(DRIVER.replace("MODEL_DIM", f"{name.upper()}_DIM").replace("MODEL", name))
    build = subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-o",
                            str(folder / "driver"), str(folder / "driver.c"), "-lm"], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[-3000:]
    np.ascontiguousarray(steps, dtype=np.float64).tofile(folder / "in.bin")
    subprocess.run([str(folder / "driver"), str(folder / "in.bin"), str(folder / "out.bin")], check=True)
    out = np.fromfile(folder / "out.bin").reshape(-1, 3)
    assert out.shape[0] == steps.shape[0]
    return out


def _steps(ev: Evaluator, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    inside = rng.uniform(ev.lower, ev.upper, (n, ev.dim))
    around = rng.uniform(ev.lower - 0.05, ev.upper + 0.05, (n // 10, ev.dim))  # outside the box too: -inf
    return np.concatenate([inside, around, [ev.lower, ev.upper]])


@pytest.mark.parametrize("name", ["talos_step", "talos_step_yaw"])
def test_the_release_in_c_answers_bit_for_bit(tmp_path, name):
    ev = release_model(name)
    steps = _steps(ev, 100_000, 11)
    got = _compiled_answers(ev, steps, tmp_path, name)
    expected = ev.predict(steps)
    assert np.isneginf(expected).sum() > 1000 and np.isfinite(expected).sum() > 90_000
    gate = np.empty(steps.shape[0])
    _predict(steps, *ev._batch_args, gate)  # the gate alone: NaN in its exact leaves
    assert np.isnan(gate).sum() > 1000  # many queries reach the trees and the features
    np.testing.assert_array_equal(got[:, 0], expected)
    np.testing.assert_array_equal(got[:, 1].astype(bool), ev.feasible(steps))
    np.testing.assert_array_equal(got[:, 2].astype(bool), ev.feasible(steps, conservative=True))


def test_a_leaf_model_in_c_answers_like_python(tmp_path):
    from pipeline.model.leaf_models import evaluator_arrays, fit_leaf_models
    from pipeline.sampling import analytic
    from pipeline.sampling.tree import refine

    lower, upper = np.array([-0.4, 0.0, -0.4, 0.0]), np.array([0.4, 0.5, 0.4, 0.5])
    ball = analytic.ball(4)
    tree = refine(lambda x: ball((x - lower) / (upper - lower)), lower, upper, 1500, batch=16, seed=2)
    nodes = tree.node_arrays()
    models = fit_leaf_models(nodes, tree.X, tree.y)
    path = tmp_path / "m.npz"
    write_evaluator(path, evaluator_arrays(models, nodes), {"dim": 4, "threshold": 0.0, "variant": "lsq"})
    ev = Evaluator.load(path)
    assert np.any(ev.arrays()["coef"][:, 1:] != 0)  # polynomial leaves, not only constants
    steps = _steps(ev, 20_000, 12)
    got = _compiled_answers(ev, steps, tmp_path, "ball")
    np.testing.assert_array_equal(got[:, 0], ev.predict(steps))  # -std=c99: no fused multiply-adds
    np.testing.assert_array_equal(got[:, 1].astype(bool), ev.feasible(steps))
    assert not got[:, 2].any()  # no conservative operating point: always false


def test_names_must_be_c_identifiers():
    with pytest.raises(ValueError, match="identifier"):
        c_header(release_model(), "talos-step")


def test_the_example_program_builds_and_answers_the_readme_steps(tmp_path):
    from pathlib import Path

    example = Path(__file__).resolve().parents[2] / "examples" / "plan_step.c"
    write_c_header(release_model(), tmp_path / "talos_step.h")
    build = subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-I", str(tmp_path),
                            str(example), "-lm", "-o", str(tmp_path / "plan_step")], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[-2000:]
    out = subprocess.run([str(tmp_path / "plan_step")], capture_output=True, text=True, check=True).stdout
    assert "forward 20 cm: f_hat +3.000, feasible 1" in out and "through the support leg" in out
    assert out.splitlines()[1].endswith("feasible 0")
