"""The model explorer page: its data from the model and the samples, and what a real browser draws of it."""

from pathlib import Path

import numpy as np
import pytest

from pipeline.model import release_model
from pipeline.viewer.browser import chromium, render
from pipeline.viewer.model_page import FIRST_START, NEAR, explorer_data, write_model_page

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def data():
    model = release_model("talos_step")
    rng = np.random.default_rng(3)
    lo, hi = np.asarray(model.lower), np.asarray(model.upper)
    x = lo + (hi - lo) * rng.random((3000, 4))
    x[:300, :2] = np.array([0.0, 0.15]) + rng.uniform(-0.01, 0.01, (300, 2))  # at the page's opening start
    f = rng.normal(size=3000) * 0.1  # the page files and draws samples; their f need not be walked here
    terms = rng.normal(size=(3000, 7))
    test_x = lo + (hi - lo) * rng.random((2000, 4))
    test_f = rng.normal(size=2000)
    return model, x, f, terms, test_x, test_f, explorer_data(model, x, f, terms, test_x, test_f, starts=(5, 4),
                                                             landings=(20, 16), max_samples=2500, seed=1)


def test_the_data_is_the_model_on_its_lattice_and_the_samples_by_nearest_start(data):
    model, x, f, terms, test_x, test_f, d = data
    assert d.f_hat.shape == (20, 16, 20)
    rng = np.random.default_rng(0)
    for k, j, i in zip(rng.integers(0, 20, 25), rng.integers(0, 16, 25), rng.integers(0, 20, 25)):
        step = np.array([*d.starts[k], d.landing_x[i], d.landing_y[j]])
        assert d.f_hat[k, j, i] == pytest.approx(float(model.predict(step)), abs=1e-12)
    assert d.samples_f.size == 2500 and len(np.unique(d.samples_x, axis=0)) == 2500  # a subset, no repeats
    for n in range(0, 2500, 97):  # each sample under its nearest lattice start if within NEAR (brute force)
        dist = np.hypot(*(d.starts - d.samples_x[n, :2]).T)
        if dist.min() <= NEAR:
            assert dist[d.samples_start[n]] == pytest.approx(dist.min())
        else:
            assert d.samples_start[n] == -1
    assert 0 < np.count_nonzero(d.samples_start >= 0) < 2500
    wrong = (np.asarray(model.predict(test_x)) > model.threshold) != (test_f > 0)
    assert len(d.errors_x) == wrong.sum() and np.array_equal(d.errors_x, test_x[wrong])


@pytest.mark.slow
def test_a_real_browser_draws_the_explorer(data, tmp_path):
    if chromium() is None:
        pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")
    *_, d = data
    page = write_model_page(tmp_path / "model.html", d)
    image, title, errors = render(page, ROOT / "reports" / "viewer" / "model_explorer.png", size=(900, 800))
    assert not errors, errors
    # the opening start (nearest lattice values to FIRST_START on each axis) and the cells its script painted
    xs, ys = np.unique(d.starts[:, 0]), np.unique(d.starts[:, 1])
    k = int(np.argmin(np.abs(ys - FIRST_START[1]))) * xs.size + int(np.argmin(np.abs(xs - FIRST_START[0])))
    accepted = int((d.f_hat[k] > d.threshold).sum())
    conservative = int((d.f_hat[k] > d.conservative_threshold).sum())
    assert accepted >= conservative > 0  # on this coarse lattice the release's two regions may coincide
    assert title == (f"blink model explorer | starts=20 landings=320 samples=2500 errors={len(d.errors_x)} | "
                     f"start={k} accepted={accepted} conservative={conservative} | console_errors=0"), title
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    dark_green = (np.abs(r - 27 / 255) < 0.08) & (np.abs(g - 120 / 255) < 0.08) & (np.abs(b - 55 / 255) < 0.08)
    assert dark_green.mean() > 0.01  # the conservative landing region of the opening swing start is drawn
    blue_dots = (np.abs(r - 33 / 255) < 0.08) & (np.abs(b - 172 / 255) < 0.08)
    assert blue_dots.sum() > 20  # the walked samples with f > 0 of that start's cell
