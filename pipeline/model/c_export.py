"""An evaluator as a dependency-free C99 header: the gate, its leaf polynomials, the classifier's trees and the step
features as static arrays and static functions, for planners that cannot load an ``.npz`` (#16).

The generated ``<name>.h`` defines, with ``NAME`` the model name in upper case::

    double name_f(const double *x);                 /* f_hat of x = (x_s, y_s, x_e, y_e), m, or of a turning
                                                       step (x_s, y_s, theta_s, x_e, y_e, theta_e), m and rad, for
                                                       a model of NAME_DIM 6; -INFINITY outside the box, NAN for a
                                                       non-finite coordinate */
    int name_feasible(const double *x);             /* name_f(x) > NAME_THRESHOLD */
    int name_feasible_conservative(const double *x);/* name_f(x) > NAME_CONSERVATIVE_THRESHOLD (0 if none) */
    NAME_DIM, NAME_THRESHOLD, NAME_CONSERVATIVE_THRESHOLD, NAME_LOWER_<i>, NAME_UPPER_<i>, NAME_CHECKSUM

Numbers are written as C99 hexadecimal floating constants (C99, or C++17 and later), so every double is the
evaluator's bit for bit; the arithmetic is the evaluator's in the same order, so the answers agree to the last bits
when the compiler does not fuse multiply-adds (``-std=c99`` does not; with GNU modes or ``-march=native`` add
``-ffp-contract=off``, else the features' radii and polynomial leaves differ in the last bits, and a feature a bit
off can take the other branch of a tree; ``-ffast-math`` is not supported: it assumes
no infinities, and the answer outside the box is -INFINITY). ``tests/model/test_c_export.py`` compiles a
header with the system compiler and compares 100 000 steps. It needs ``<math.h>`` (``sqrt``, and ``cos`` and
``sin`` for turning steps; link with ``-lm``) and ``<stdint.h>``. The arrays are ``static const``: include the
header in one translation unit and call the functions from there (each unit that includes it gets its own copy of
the tables).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pipeline.fileio import make_readable
from pipeline.model.ensemble import Ensemble, self_looping
from pipeline.model.evaluator import Evaluator, jump_table
from pipeline.model.features import HIP_FACTORS, N_FEATURES, SOLE_REACH, n_features

_KIND_CONSTANT, _KIND_POLYNOMIAL, _KIND_EXACT = -1, -2, -3
GROUP = 8
"""Trees the C classifier descends together (independent chains of loads overlap)."""


def _hex(values) -> str:
    out = []
    for v in np.asarray(values, dtype=np.float64).ravel().tolist():
        if v == np.inf:
            out.append("INFINITY")
        elif v == -np.inf:
            out.append("-INFINITY")
        else:
            out.append(float(v).hex())
    return _wrap(out)


def _ints(values) -> str:
    return _wrap([str(int(v)) for v in np.asarray(values).ravel().tolist()])


def _wrap(items: list[str], per_line: int = 8) -> str:
    return ",\n".join("  " + ", ".join(items[i: i + per_line]) for i in range(0, len(items), per_line)) or "  0"


def _structs(*columns) -> str:
    """Initialisers ``{a, b, ...}`` of structs, one per row of the columns (floats as hex constants)."""
    cells = []
    for column in columns:
        column = np.asarray(column)
        if column.dtype.kind == "f":
            cells.append([c.strip() for c in _hex(column).replace("\n", "").split(",")])
        else:
            cells.append([str(int(v)) for v in column.ravel().tolist()])
    return _wrap(["{" + ", ".join(row) + "}" for row in zip(*cells)], 4)


def c_header(evaluator: Evaluator, name: str) -> str:
    """The C99 header text of ``evaluator`` with functions ``<name>_f`` etc. (``name``: a C identifier)."""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ValueError(f"the C name must be an identifier (letters, digits, _), got {name!r}")
    a, h = evaluator.arrays(), evaluator.header
    d = int(a["lower"].size)
    if d not in (4, 6):
        raise ValueError(f"the C export covers step models of dimension 4 or 6, this one has dimension {d}")
    up = name.upper()
    m = a["split_dim"].size
    leaf = a["children"][:, 0] < 0
    rows = a["leaf_row"]
    kind = np.asarray(a["split_dim"], dtype=np.int64).copy()
    value = np.asarray(a["split_value"], dtype=np.float64).copy()
    row = np.zeros(m, dtype=np.int64)
    exact = np.zeros(m, dtype=bool)
    exact[leaf] = a["leaf_exact"][rows[leaf]] != 0
    constant = np.zeros(m, dtype=bool)
    constant[leaf] = ~exact[leaf] & np.all(a["coef"][rows[leaf], 1:] == 0.0, axis=1)
    polynomial = leaf & ~exact & ~constant
    kind[exact], kind[constant], kind[polynomial] = _KIND_EXACT, _KIND_CONSTANT, _KIND_POLYNOMIAL
    value[leaf & ~constant] = 0.0
    value[constant] = a["coef"][rows[constant], 0]
    poly_rows = rows[polynomial]
    row[polynomial] = np.arange(poly_rows.size)
    poly = np.column_stack([a["center"][poly_rows], a["inv_half_width"][poly_rows], a["coef"][poly_rows]])
    if poly.shape[0] == 0:
        poly = np.zeros((1, 2 * d + a["coef"].shape[1]))
    ens = {k: a[f"ens_{k}"] for k in ("feature", "threshold", "left", "right", "value", "roots")}
    if ens["roots"].size == 0:  # a leaf-model file: one empty tree, never reached
        ens = {k: np.array(v) for k, v in
               {"feature": [0], "threshold": [0.0], "left": [-1], "right": [-1], "value": [0.0], "roots": [0]}.items()}
    table, depth = self_looping(
        Ensemble(*(np.asarray(ens[k]) for k in ("feature", "threshold", "left", "right", "value", "roots")),
                 baseline=float(h.get("ensemble_baseline", 0.0)), n_features=n_features(d)))
    step, loop_feature, loop_threshold = table["step"], table["feature"], table["threshold"]
    conservative = h.get("conservative_threshold")
    threshold = float(h.get("threshold", 0.0))
    hip = float(h.get("hip_offset", 1.0))
    clip = float(h.get("clip", 1.0))
    baseline = float(h.get("ensemble_baseline", 0.0))
    p = 2 * d + a["coef"].shape[1]
    group_depth = np.array([depth[i: i + GROUP].max() for i in range(0, depth.size, GROUP)])
    full_groups = len(ens["roots"]) // GROUP

    def descend_tree(n: str) -> str:
        return f"{n} = {name}_ens[{n}].step + (features[{name}_ens[{n}].feature] > {name}_ens[{n}].threshold)"
    inner = ~leaf
    if np.all(a["children"][inner, 1] == a["children"][inner, 0] + 1):  # siblings side by side: no branch
        descend = "node->left + (x[node->kind] >= node->value)"
    else:
        descend = "(x[node->kind] >= node->value ? node->right : node->left)"
    jump, scale, bounds, side = jump_table(np.stack([a["lower"], a["upper"]]).astype(np.float64),
                                           np.column_stack([a["split_dim"], a["children"]]).astype(np.int32),
                                           np.asarray(a["split_value"], dtype=np.float64))
    # a cell inside one constant leaf answers from tables of its own (a flag and 8 bytes a cell): no node is read
    cell_constant = (kind[jump] == _KIND_CONSTANT).astype(np.int64)
    cell_value = np.where(cell_constant != 0, value[jump], 0.0)
    guard = f"BLINK_{up}_H"
    box = "\n".join(f"#define {up}_LOWER_{i} {float(a['lower'][i]).hex()}\n#define {up}_UPPER_{i} "
                    f"{float(a['upper'][i]).hex()}" for i in range(d))
    conservative_c = "INFINITY" if conservative is None else float(conservative).hex()
    model_name, robot = h.get("name", name), h.get("robot", "talos")
    step_doc = ("x = (x_s, y_s, x_e, y_e) in m: the swing sole's start and landing in the support-sole frame" if d == 4
                else "x = (x_s, y_s, theta_s, x_e, y_e, theta_e) in m and rad: the swing sole's start and landing\n"
                     " * poses (position, yaw) in the support-sole frame (a turning step)")
    positions = "xs = x[0], ys = x[1], xe = x[2], ye = x[3]" if d == 4 else "xs = x[0], ys = x[1], xe = x[3], ye = x[4]"
    turning = "" if d == 4 else _turning_features_c(name)
    return f"""/* {name}.h: footstep feasibility model "{model_name}" of {robot}, generated by `blink export --format c`
 * from an evaluator with checksum {evaluator.checksum}.
 * {step_doc}.
 * {name}_f(x) > {up}_THRESHOLD: feasible. Do not edit: regenerate it from the evaluator. C99, <math.h> (-lm). */
#ifndef {guard}
#define {guard}

#include <math.h>
#include <stdint.h>

#define {up}_DIM {d}
#define {up}_THRESHOLD {threshold.hex()}
#define {up}_HAS_CONSERVATIVE {0 if conservative is None else 1}
#define {up}_CONSERVATIVE_THRESHOLD {conservative_c}
#define {up}_CHECKSUM "{evaluator.checksum}"
{box}

/* gate: per node its split value (a constant leaf: its f_hat), the split dimension (at a leaf its kind: -1
   constant, -2 polynomial, -3 exact), children (-1 at a leaf) and the row of a polynomial leaf: one struct, so
   that a step of the descent reads one cache line */
typedef struct {{ double value; int32_t kind, left, right, row; }} {name}_node_t;
static const {name}_node_t {name}_nodes[{m}] = {{
{_structs(value, kind, a['children'][:, 0], a['children'][:, 1], row)}
}};
/* where the gate's descent starts: the box cut into {side} cells per axis (boundaries {name}_bounds, cells per
   metre {name}_scale), each cell's start node the deepest node every point of the cell passes (as the Python
   evaluator's batches start: pipeline.model.evaluator.jump_table) */
static const int32_t {name}_jump[{jump.size}] = {{
{_ints(jump)}
}};
/* 1 where a cell lies inside one constant leaf of the gate, whose f_hat is the cell's value (an integer flag,
   not a NAN value, so that -ffast-math cannot fold the test away); 0: descend from the cell's start node */
static const unsigned char {name}_cell_constant[{jump.size}] = {{
{_ints(cell_constant)}
}};
static const double {name}_cell_value[{jump.size}] = {{
{_hex(cell_value)}
}};
static const double {name}_bounds[{d}][{side + 1}] = {{
{_wrap(["{" + _hex(r).strip() + "}" for r in bounds], 1)}
}};
static const double {name}_scale[{d}] = {{
{_hex(scale)}
}};

/* polynomial leaves: center ({d}), inv_half_width ({d}), coefficients of (1, u_i, u_i u_j for i <= j) */
static const double {name}_poly[{poly.shape[0]}][{p}] = {{
{_wrap(["{" + _hex(r).strip() + "}" for r in poly], 1)}
}};
/* boosted trees of the exact leaves, self-looping (pipeline.model.ensemble.self_looping): per node the threshold,
   the feature and the next node (the left child, the right one being next to it; a leaf: itself, threshold
   +INFINITY), so that every tree is descended in a fixed number of branch-free steps; leaf values; the root of
   every tree and the depth of every group of {GROUP} trees */
typedef struct {{ double threshold; int32_t feature, step; }} {name}_tree_node_t;
static const {name}_tree_node_t {name}_ens[{step.size}] = {{
{_structs(loop_threshold, loop_feature, step)}
}};
static const double {name}_ens_value[{step.size}] = {{
{_hex(ens['value'])}
}};
static const int32_t {name}_ens_roots[{len(ens['roots'])}] = {{
{_ints(ens['roots'])}
}};
static const int32_t {name}_ens_group_depth[{group_depth.size}] = {{
{_ints(group_depth)}
}};

/* the classifier's step features (pipeline.model.features, same order and arithmetic) */
static inline double {name}_radius(double a, double b) {{ return sqrt(a * a + b * b); }}
static inline void {name}_features(const double *x, double *out)
{{
    const double {positions};
    const double dx = xe - xs, dy = ye - ys;
    const double factors[{len(HIP_FACTORS)}] = {{{", ".join(float(f).hex() for f in HIP_FACTORS)}}};
    double dd, t;
    int k, i;
    out[0] = xs; out[1] = ys; out[2] = xe; out[3] = ye;
    out[4] = dx; out[5] = dy; out[6] = 0.5 * (xe + xs); out[7] = 0.5 * (ye + ys);
    out[8] = {name}_radius(xe, ye); out[9] = {name}_radius(xs, ys); out[10] = {name}_radius(dx, dy);
    k = 11;
    for (i = 0; i < {len(HIP_FACTORS)}; ++i) {{
        const double hh = factors[i] * {hip.hex()};
        out[k] = {name}_radius(xe, ye - hh);
        out[k + 1] = {name}_radius(xs, ys - hh);
        k += 2;
    }}
    dd = dx * dx + dy * dy;
    t = 0.0;
    if (dd > 0.0) {{
        t = -(xs * dx + ys * dy) / dd;
        t = t < 0.0 ? 0.0 : t;
        t = t > 1.0 ? 1.0 : t;
    }}
    out[k] = {name}_radius(xs + t * dx, ys + t * dy);
    out[k + 1] = ys < ye ? ys : ye;{turning}
}}

static inline double {name}_classifier(const double *x)
{{
    double features[{n_features(d)}];
    double acc = {baseline.hex()};
    int g, s;
    {name}_features(x, features);
    /* {GROUP} trees at a time: their descents are independent chains of loads that overlap (a tree past its
       deepest leaf stays on it), each in a variable of its own; the values are added in tree order, as the Python
       evaluator adds them */
    for (g = 0; g < {full_groups}; ++g) {{
        const int32_t *root = {name}_ens_roots + g * {GROUP};
        int32_t {", ".join(f"n{j} = root[{j}]" for j in range(GROUP))};
        for (s = 0; s < {name}_ens_group_depth[g]; ++s) {{
{chr(10).join(f"            {descend_tree(f'n{j}')};" for j in range(GROUP))}
        }}
{chr(10).join(f"        acc += {name}_ens_value[n{j}];" for j in range(GROUP))}
    }}
    for (g = {full_groups * GROUP}; g < {len(ens['roots'])}; ++g) {{  /* the last, partial group: tree by tree */
        int32_t n0 = {name}_ens_roots[g];
        for (s = 0; s < {name}_ens_group_depth[g / {GROUP}]; ++s)
            {descend_tree('n0')};
        acc += {name}_ens_value[n0];
    }}
    return acc < -{clip.hex()} ? -{clip.hex()} : (acc > {clip.hex()} ? {clip.hex()} : acc);
}}

static inline double {name}_f(const double *x)
{{
    const double lower[{d}] = {{{", ".join(f"{up}_LOWER_{i}" for i in range(d))}}};
    const double upper[{d}] = {{{", ".join(f"{up}_UPPER_{i}" for i in range(d))}}};
    const {name}_node_t *node;
    int i, cell = 0, stride = 1;
    for (i = 0; i < {d}; ++i)
        if (!isfinite(x[i]))
            return NAN;
    for (i = 0; i < {d}; ++i)
        if (!(lower[i] <= x[i] && x[i] <= upper[i]))
            return -INFINITY;
    for (i = 0; i < {d}; ++i) {{  /* the start cell: from the scale, moved where rounding put it across a boundary */
        int c = (int)((x[i] - {name}_bounds[i][0]) * {name}_scale[i]);
        if (c > {side - 1})
            c = {side - 1};
        while (c > 0 && x[i] < {name}_bounds[i][c])
            --c;
        while (c < {side - 1} && x[i] >= {name}_bounds[i][c + 1])
            ++c;
        cell += c * stride;
        stride *= {side};
    }}
    if ({name}_cell_constant[cell])
        return {name}_cell_value[cell];
    node = {name}_nodes + {name}_jump[cell];
    while (node->left >= 0)
        node = {name}_nodes + {descend};
    if (node->kind == {_KIND_CONSTANT})
        return node->value;
    if (node->kind == {_KIND_EXACT})
        return {name}_classifier(x);
    {{
        const double *leaf = {name}_poly[node->row];
        double u[{d}], acc;
        int j, p = {2 * d};
        for (i = 0; i < {d}; ++i)
            u[i] = (x[i] - leaf[i]) * leaf[{d} + i];
        acc = leaf[p++];
        for (i = 0; i < {d}; ++i)
            acc += leaf[p++] * u[i];
        for (i = 0; i < {d}; ++i)
            for (j = i; j < {d}; ++j)
                acc += leaf[p++] * u[i] * u[j];
        return acc;
    }}
}}

static inline int {name}_feasible(const double *x) {{ return {name}_f(x) > {up}_THRESHOLD; }}
static inline int {name}_feasible_conservative(const double *x)
{{
    return {up}_HAS_CONSERVATIVE && {name}_f(x) > {up}_CONSERVATIVE_THRESHOLD;
}}

#endif /* {guard} */
"""


def _turning_features_c(name: str) -> str:
    """The C of :func:`pipeline.model.features._turning_into` (same order and arithmetic), inside ``name_features``
    after the position features: ``x`` is the turning step (6,), ``out`` from index N_FEATURES."""
    return f"""
    /* turning features: the yaws, their difference, the toe and heel points of the turned soles and their radii */
    {{
        const double poses[2][3] = {{{{xe, ye, x[5]}}, {{xs, ys, x[2]}}}};
        int p, r;
        k = {N_FEATURES};
        out[k] = x[2]; out[k + 1] = x[5]; out[k + 2] = x[5] - x[2];
        k += 3;
        r = k + 8;
        for (p = 0; p < 2; ++p) {{
            const double cx = {SOLE_REACH.hex()} * cos(poses[p][2]), cy = {SOLE_REACH.hex()} * sin(poses[p][2]);
            double sign;
            for (sign = 1.0; sign >= -1.0; sign -= 2.0) {{
                const double px = poses[p][0] + sign * cx, py = poses[p][1] + sign * cy;
                out[k] = px; out[k + 1] = py;
                out[r] = {name}_radius(px, py);
                k += 2;
                r += 1;
            }}
        }}
    }}"""


def write_c_header(evaluator: Evaluator, path: str | Path, name: str | None = None) -> Path:
    """Write :func:`c_header` to ``path`` (name: the file's stem by default) atomically; returns the path."""
    path = Path(path)
    text = c_header(evaluator, name or path.stem)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    make_readable(tmp)
    tmp.replace(path)
    return path
