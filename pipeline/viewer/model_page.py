"""The model explorer: one self-contained page (no network, no library) where a user picks the swing start and sees
the landings the model accepts, at both operating points, beside the walked samples and the test-set errors.

Data (computed here, drawn by a small script of the page on a canvas):

* the model's f_hat on a lattice: ``starts`` swing starts (x_s, y_s) over the box's start range times
  ``landings`` landings (x_e, y_e) over its landing range (int16, f_hat x 1e4, clipped to +-3.2);
* the training samples (at most ``max_samples``, a seeded subset), each filed under its nearest lattice start if
  it is within :data:`NEAR`, with
  f (dots blue for f > 0, red for f <= 0, paler toward 0) and its seven terms (hover: the nearest one's values);
* the test steps the model gets wrong at the default operating point (false accepts and false rejects), filed the
  same way.

The lattice is 13 x 13 starts by default, 7.5 cm apart in x_s and 5 cm in y_s over the Talos box.

The page sets ``document.title`` to ``"blink model explorer | starts=S landings=L samples=N errors=E | start=k
accepted=A conservative=B | console_errors=C"`` once it has drawn (k: the opening lattice start; A, B: the cells it
painted accepted at each operating point), for tests in a headless browser.
"""

from __future__ import annotations

import base64
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.params import TERM_NAMES
from pipeline.validation import TURNING_POSITION_COLUMNS, TURNING_YAW_COLUMNS
from pipeline.viewer.html import ERROR_COUNTER, write_text

FIRST_START = (0.0, 0.17)
"""The swing start the page opens on (m): beside the support sole, Talos's stance width."""


@dataclass(frozen=True)
class ExplorerData:
    """What the page draws. ``starts`` (S, 2) m; ``landing_x`` (nx,), ``landing_y`` (ny,) m; ``f_hat`` (S, ny, nx);
    ``samples_x`` (N, 4), ``samples_f`` (N,), ``samples_terms`` (N, 7), ``samples_start`` (N,) lattice start index
    (-1: none within :data:`NEAR`);
    ``errors_x`` (E, 4), ``errors_kind`` (E,) 1 false accept / 0 false reject, ``errors_start`` (E,);
    ``threshold``, ``conservative_threshold`` (inf: none); ``lower``, ``upper`` (4,) the step box; ``sole_x``,
    ``sole_y`` the sole rectangle in its frame, m."""

    starts: np.ndarray
    landing_x: np.ndarray
    landing_y: np.ndarray
    f_hat: np.ndarray
    samples_x: np.ndarray
    samples_f: np.ndarray
    samples_terms: np.ndarray
    samples_start: np.ndarray
    errors_x: np.ndarray
    errors_kind: np.ndarray
    errors_start: np.ndarray
    threshold: float
    conservative_threshold: float
    lower: np.ndarray
    upper: np.ndarray
    sole_x: tuple[float, float] = (-0.108, 0.097)
    sole_y: tuple[float, float] = (-0.062, 0.062)


NEAR = 0.02
"""m: a sample (or test error) is drawn for a lattice start when its swing start is this close to it (a wider
cell mixes starts whose accepted regions differ: a start 5 cm nearer the support sole loses most landings)."""


def _nearest_start(x: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """(n,) the nearest lattice start of each step's swing start, -1 when it is farther than :data:`NEAR`."""
    d2 = ((x[:, None, :2] - starts[None]) ** 2).sum(axis=2)
    nearest = np.argmin(d2, axis=1)
    return np.where(d2[np.arange(len(x)), nearest] <= NEAR**2, nearest, -1).astype(np.int32)


def explorer_data(evaluator, samples_x: np.ndarray, samples_f: np.ndarray, samples_terms: np.ndarray,
                  test_x: np.ndarray, test_f: np.ndarray, *, starts: tuple[int, int] = (13, 13),
                  landings: tuple[int, int] = (72, 56), max_samples: int = 20000, seed: int = 0,
                  sole_x: tuple[float, float] = (-0.108, 0.097),
                  sole_y: tuple[float, float] = (-0.062, 0.062)) -> ExplorerData:
    """The page's data for ``evaluator`` (a :class:`pipeline.model.evaluator.Evaluator`), its training samples
    (x (n, 4), f (n,), terms (n, 7)) and test steps (x (m, 4), f (m,)).

    A turning-step model (dim 6) is shown on its slice without yaw: landings asked with theta_s = theta_e = 0, and
    the samples and test errors whose two yaws are within ``YAW_WINDOW`` of 0, drawn at their positions."""
    if evaluator.dim == 6:
        return _yaw_zero_slice(evaluator, samples_x, samples_f, samples_terms, test_x, test_f, starts=starts,
                               landings=landings, max_samples=max_samples, seed=seed, sole_x=sole_x, sole_y=sole_y)
    lower, upper = np.asarray(evaluator.lower, dtype=float), np.asarray(evaluator.upper, dtype=float)
    sx, sy = (np.linspace(lower[i], upper[i], k) for i, k in zip((0, 1), starts))
    start_grid = np.array([(a, b) for b in sy for a in sx])
    lx, ly = np.linspace(lower[2], upper[2], landings[0]), np.linspace(lower[3], upper[3], landings[1])
    gx, gy = np.meshgrid(lx, ly)
    queries = np.concatenate([np.column_stack([np.full(gx.size, s[0]), np.full(gx.size, s[1]), gx.ravel(),
                                               gy.ravel()]) for s in start_grid])
    f_hat = np.asarray(evaluator.predict(queries), dtype=float).reshape(len(start_grid), landings[1], landings[0])
    keep = np.arange(samples_f.size)
    if keep.size > max_samples:
        keep = np.sort(np.random.default_rng(seed).choice(keep.size, max_samples, replace=False))
    predicted = np.asarray(evaluator.predict(test_x), dtype=float) > evaluator.threshold
    wrong = predicted != (test_f > 0)
    errors_x = test_x[wrong]
    return ExplorerData(
        starts=start_grid, landing_x=lx, landing_y=ly, f_hat=f_hat, samples_x=samples_x[keep],
        samples_f=samples_f[keep], samples_terms=samples_terms[keep], samples_start=_nearest_start(samples_x[keep],
                                                                                                  start_grid),
        errors_x=errors_x, errors_kind=predicted[wrong].astype(np.int8), errors_start=_nearest_start(errors_x,
                                                                                                    start_grid),
        threshold=float(evaluator.threshold), conservative_threshold=float(evaluator.conservative_threshold),
        lower=lower, upper=upper, sole_x=tuple(sole_x), sole_y=tuple(sole_y))


YAW_WINDOW = 0.05
"""rad: the turning samples and test errors a page without yaw shows (both yaws within this of 0)."""


class _YawZero:
    """A turning-step evaluator seen on theta_s = theta_e = 0: 4-number queries, the position box."""

    def __init__(self, evaluator):
        self._evaluator = evaluator
        self.dim = 4
        positions = list(TURNING_POSITION_COLUMNS)
        self.lower, self.upper = evaluator.lower[positions], evaluator.upper[positions]
        self.threshold, self.conservative_threshold = evaluator.threshold, evaluator.conservative_threshold

    def predict(self, x):
        x = np.atleast_2d(np.asarray(x, dtype=float))
        zero = np.zeros(x.shape[0])
        return self._evaluator.predict(np.column_stack([x[:, 0], x[:, 1], zero, x[:, 2], x[:, 3], zero]))


def _yaw_zero_slice(evaluator, samples_x, samples_f, samples_terms, test_x, test_f, **kw) -> ExplorerData:
    yaws, positions = list(TURNING_YAW_COLUMNS), list(TURNING_POSITION_COLUMNS)
    near = np.all(np.abs(samples_x[:, yaws]) <= YAW_WINDOW, axis=1)
    near_test = np.all(np.abs(test_x[:, yaws]) <= YAW_WINDOW, axis=1)
    return explorer_data(_YawZero(evaluator), samples_x[near][:, positions], samples_f[near], samples_terms[near],
                         test_x[near_test][:, positions], test_f[near_test], **kw)


def _b64(array: np.ndarray, dtype) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")


def _payload(d: ExplorerData, title: str) -> dict:
    finite = np.isfinite(d.conservative_threshold)
    return {
        "title": title, "starts": d.starts.round(4).tolist(), "lx": d.landing_x.round(4).tolist(),
        "ly": d.landing_y.round(4).tolist(), "lower": d.lower.tolist(), "upper": d.upper.tolist(),
        "threshold": d.threshold, "conservative": d.conservative_threshold if finite else None,
        "fhat": _b64(np.clip(np.nan_to_num(d.f_hat, nan=-3.2), -3.2, 3.2) * 1e4, "<i2"),
        "sx": _b64(d.samples_x, "<f4"), "sf": _b64(d.samples_f, "<f4"), "st": _b64(d.samples_terms, "<f4"),
        "ss": _b64(d.samples_start, "<i4"), "ex": _b64(d.errors_x, "<f4"), "ek": _b64(d.errors_kind, "<i1"),
        "es": _b64(d.errors_start, "<i4"), "terms": list(TERM_NAMES),
        "sole": [*d.sole_x, *d.sole_y], "first": list(FIRST_START), "near": NEAR,
    }


SCRIPT = r"""
const D = JSON.parse(document.getElementById("data").textContent);
function arr(b64, T) { const s = atob(b64); const u = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i); return new T(u.buffer); }
const fhat = arr(D.fhat, Int16Array), sx = arr(D.sx, Float32Array), sf = arr(D.sf, Float32Array),
  st = arr(D.st, Float32Array), ss = arr(D.ss, Int32Array), ex = arr(D.ex, Float32Array), ek = arr(D.ek, Int8Array),
  es = arr(D.es, Int32Array);
const nx = D.lx.length, ny = D.ly.length, S = D.starts.length, N = sf.length, E = ek.length;
const canvas = document.getElementById("plane"), ctx = canvas.getContext("2d");
const W = canvas.width, H = canvas.height, pad = 40;
const X = x => pad + (x - D.lower[2]) / (D.upper[2] - D.lower[2]) * (W - 2 * pad);
const Y = y => H - pad - (y - D.lower[3]) / (D.upper[3] - D.lower[3]) * (H - 2 * pad);
const sxs = [...new Set(D.starts.map(s => s[0]))], sys = [...new Set(D.starts.map(s => s[1]))];
const slx = document.getElementById("xs"), sly = document.getElementById("ys");
slx.max = sxs.length - 1; sly.max = sys.length - 1;
const nearest = (v, t) => v.reduce((b, x, i) => Math.abs(x - t) < Math.abs(v[b] - t) ? i : b, 0);
slx.value = nearest(sxs, D.first[0]); sly.value = nearest(sys, D.first[1]);
let shown = [], accepted = 0, safe = 0;
function fColour(f) {  // blue for f > 0, red for f <= 0, paler toward f = 0 (|f| clipped at 0.1)
  const a = Math.min(Math.abs(f) / 0.1, 1), mix = (c, w) => Math.round(w + (c - w) * (0.35 + 0.65 * a));
  return f > 0 ? `rgb(${mix(33, 220)},${mix(102, 220)},${mix(172, 235)})`
               : `rgb(${mix(214, 240)},${mix(96, 200)},${mix(77, 190)})`;
}
function start() { return (+sly.value) * sxs.length + (+slx.value); }
function draw() {
  const k = start(), s = D.starts[k];
  document.getElementById("start").textContent = "swing start (" + s[0].toFixed(3) + ", " + s[1].toFixed(3) + ") m";
  ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, H);
  const dx = D.lx[1] - D.lx[0], dy = D.ly[1] - D.ly[0];  // each cell centred on its lattice point
  accepted = 0; safe = 0;
  for (let j = 0; j < ny; j++) for (let i = 0; i < nx; i++) {
    const v = fhat[(k * ny + j) * nx + i] / 1e4;
    const sure = D.conservative !== null && v > D.conservative;
    accepted += v > D.threshold; safe += sure;
    ctx.fillStyle = sure ? "#1b7837" : (v > D.threshold ? "#a6dba0" : "#f0f0f0");
    const x0 = Math.max(X(D.lx[i] - dx / 2), X(D.lower[2])), x1 = Math.min(X(D.lx[i] + dx / 2), X(D.upper[2]));
    const y0 = Math.min(Y(D.ly[j] - dy / 2), Y(D.lower[3])), y1 = Math.max(Y(D.ly[j] + dy / 2), Y(D.upper[3]));
    ctx.fillRect(x0, y1, x1 - x0 + 0.5, y0 - y1 + 0.5);
  }
  const [x0, x1, y0, y1] = D.sole;
  ctx.strokeStyle = "#333"; ctx.strokeRect(X(x0), Y(y1), X(x1) - X(x0), Y(y0) - Y(y1));
  ctx.strokeStyle = "#2166ac"; ctx.strokeRect(X(s[0] + x0), Y(s[1] + y1), X(x1) - X(x0), Y(y0) - Y(y1));
  shown = [];
  for (let n = 0; n < N; n++) if (ss[n] === k) {
    shown.push(n); ctx.fillStyle = fColour(sf[n]);
    ctx.beginPath(); ctx.arc(X(sx[4 * n + 2]), Y(sx[4 * n + 3]), 2.5, 0, 2 * Math.PI); ctx.fill();
  }
  let errors = 0;
  ctx.lineWidth = 2;
  for (let e = 0; e < E; e++) if (es[e] === k) {
    errors++; const x = X(ex[4 * e + 2]), y = Y(ex[4 * e + 3]);
    ctx.strokeStyle = ek[e] ? "#000000" : "#762a83";
    ctx.beginPath(); ctx.moveTo(x - 4, y - 4); ctx.lineTo(x + 4, y + 4);
    ctx.moveTo(x - 4, y + 4); ctx.lineTo(x + 4, y - 4); ctx.stroke();
  }
  ctx.lineWidth = 1; ctx.fillStyle = "#000"; ctx.font = "12px sans-serif";
  ctx.fillText("x_e (m)", W / 2, H - 8); ctx.fillText("y_e (m)", 4, pad - 10);
  for (const t of [D.lower[2], 0, D.upper[2]]) ctx.fillText(t.toFixed(2), X(t) - 10, H - pad + 14);
  for (const t of [D.lower[3], 0, D.upper[3]]) ctx.fillText(t.toFixed(2), 4, Y(t) + 4);
  document.getElementById("counts").textContent = shown.length + " walked samples whose swing start is within " +
    D.near * 100 + " cm of this one (the region is drawn for this start exactly), " + errors +
    " test errors (x: false accept, purple x: false reject)";
}
canvas.addEventListener("mousemove", ev => {
  const r = canvas.getBoundingClientRect(), px = ev.clientX - r.left, py = ev.clientY - r.top;
  const xe = D.lower[2] + (px - pad) / (W - 2 * pad) * (D.upper[2] - D.lower[2]);
  const ye = D.lower[3] + (H - pad - py) / (H - 2 * pad) * (D.upper[3] - D.lower[3]);
  const i = Math.round((xe - D.lx[0]) / (D.lx[1] - D.lx[0])), j = Math.round((ye - D.ly[0]) / (D.ly[1] - D.ly[0]));
  if (i < 0 || j < 0 || i >= nx || j >= ny) return;
  const value = fhat[(start() * ny + j) * nx + i] / 1e4;
  let text = "landing (" + xe.toFixed(3) + ", " + ye.toFixed(3) + "): f_hat " + value.toFixed(4);
  let best = -1, bd = 1e9;
  for (const n of shown) {
    const d = (sx[4 * n + 2] - xe) ** 2 + (sx[4 * n + 3] - ye) ** 2;
    if (d < bd) { bd = d; best = n; }
  }
  if (best >= 0) {
    text += "\nnearest sample (" + Array.from(sx.slice(4 * best, 4 * best + 4)).map(v => v.toFixed(3)).join(", ") +
      "): f " + sf[best].toFixed(4) + "\n" + D.terms.map((t, q) => t + " " + st[7 * best + q].toFixed(3)).join("  ");
  }
  document.getElementById("hover").textContent = text;
});
slx.addEventListener("input", draw); sly.addEventListener("input", draw);
draw();
document.title = D.title + " | starts=" + S + " landings=" + (nx * ny) + " samples=" + N + " errors=" + E +
  " | start=" + start() + " accepted=" + accepted + " conservative=" + safe + " | console_errors=" + window.blinkErrors;
"""

PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>body {{ font: 13px sans-serif; margin: 12px; }} #hover {{ white-space: pre-line; min-height: 4em; }}
.legend span {{ display: inline-block; width: 12px; height: 12px; margin: 0 4px 0 12px;
  vertical-align: middle; }}</style>
</head><body>
<h3>{title}</h3>
<div>swing start x_s <input id="xs" type="range" min="0" step="1"> y_s <input id="ys" type="range" min="0" step="1">
<span id="start"></span></div>
<div class="legend"><span style="background:#1b7837"></span>accepted, conservative point
<span style="background:#a6dba0"></span>accepted (f_hat &gt; {threshold})
<span style="background:#f0f0f0"></span>rejected
<span style="background:#2166ac"></span>walked f &gt; 0<span style="background:#d6604d"></span>walked f &lt;= 0
(paler near f = 0)
(black rectangle: support sole; blue: swing start)</div>
<canvas id="plane" width="760" height="560"></canvas>
<div id="counts"></div><div id="hover"></div>
<script id="data" type="application/json">{data}</script>
<script>{error_counter}</script>
<script>{script}</script>
</body></html>
"""


def write_model_page(path: str | Path, data: ExplorerData, *, title: str = "blink model explorer") -> Path:
    """Write the explorer page of ``data`` to ``path`` (atomically; ``ValueError`` in one line if it cannot)."""
    payload = json.dumps(_payload(data, title)).replace("</", "<\\/")
    html = PAGE.format(title=title, threshold=f"{data.threshold:.3g}", data=payload, script=SCRIPT,
                       error_counter=ERROR_COUNTER)
    return write_text(path, html)
