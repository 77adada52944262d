"""Figures for reports/ (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_step_trajectory(traj, path: str | Path) -> Path:
    """Four panels: ZMP/CoM over time per axis, top view, swing height and leg joints. Saved as PNG."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
    t = traj.t
    ax = axes[0, 0]
    for i, (axis, color) in enumerate((("x", "tab:blue"), ("y", "tab:orange"))):
        ax.plot(t, traj.zmp_ref[:, i], "--", color=color, lw=1, label=f"ZMP ref {axis}")
        ax.plot(t, traj.zmp_planned[:, i], color=color, lw=1, alpha=0.6, label=f"cart-table ZMP {axis}")
        ax.plot(t, traj.com[:, i], color=color, lw=2, label=f"whole-body CoM {axis}")
    ax.set(xlabel="t [s]", ylabel="position [m]", title="ZMP reference, cart-table ZMP and CoM")
    ax.legend(fontsize=7, ncol=2)

    ax = axes[0, 1]
    foot_l, foot_w = 0.2, 0.11  # drawing only; approximate Talos sole outline
    start, landing = traj.swing_poses
    for (x, y, yaw), label in (((0.0, 0.0, 0.0), "support (right)"), (start, "swing start"),
                               (landing, "swing landing")):
        ax.add_patch(plt.Rectangle((x - foot_l / 2, y - foot_w / 2), foot_l, foot_w, fill=False, lw=1.5,
                                   angle=np.degrees(yaw), rotation_point="center"))
        ax.annotate(label, (x, y), fontsize=7, ha="center")
    ax.plot(traj.zmp_ref[:, 0], traj.zmp_ref[:, 1], "k--", lw=1, label="ZMP ref")
    ax.plot(traj.com[:, 0], traj.com[:, 1], "r", lw=2, label="CoM")
    ax.plot(traj.left_sole[:, 0], traj.left_sole[:, 1], "g", lw=1, label="swing sole")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="top view (support sole frame)", aspect="equal")
    ax.legend(fontsize=7)

    ax = axes[1, 0]
    ax.plot(t, traj.left_sole[:, 2], label="swing sole height [m]")
    ax.plot(t, traj.com_error * 1e3, label="CoM error [mm]")
    ax.plot(t, np.linalg.norm(traj.zmp_planned - traj.zmp_ref, axis=1) * 1e3, label="ZMP tracking error [mm]")
    ax.set(xlabel="t [s]", title="swing height and errors")
    ax.legend(fontsize=7)

    ax = axes[1, 1]
    ax.plot(t, traj.q[:, 7:], lw=1)
    ax.set(xlabel="t [s]", ylabel="angle [rad]", title="leg joints (left 1-6, right 1-6)")
    fig.suptitle(f"step {np.array2string(traj.step, precision=3)} m, duration {traj.duration:.2f} s")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _draw_sole(ax, center, oracle, yaw: float = 0.0, **kw) -> None:
    """The sole rectangle of ``oracle`` with its frame at ``center`` (2,), m, turned by ``yaw``, rad (an oracle with
    the robot's sole patch filled in: :func:`pipeline.oracle.feasibility.robot_oracle`)."""
    if oracle.sole_x is None or oracle.sole_y is None:
        raise ValueError("the plot needs the sole patch: pass robot_oracle(oracle, robot)")
    (x0, x1), (y0, y1) = oracle.sole_x, oracle.sole_y
    corners = np.array([x0 + 1j * y0, x1 + 1j * y0, x1 + 1j * y1, x0 + 1j * y1]) * np.exp(1j * yaw)
    corners += complex(center[0], center[1])
    ax.add_patch(plt.Polygon(np.column_stack([corners.real, corners.imag]), closed=True, fill=False, **kw))


def plot_f_slice(x_e: np.ndarray, y_e: np.ndarray, f: np.ndarray, limiting: np.ndarray, start, term_names,
                 oracle, path: str | Path) -> Path:
    """f over landing positions (x_e, y_e) for a fixed swing start, and the term that limits it.

    ``x_e`` (nx,), ``y_e`` (ny,) m; ``f``, ``limiting`` (ny, nx).
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap, TwoSlopeNorm

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), constrained_layout=True)
    ax = axes[0]
    finite = np.where(np.isfinite(f), f, np.nan)
    vmax = max(float(np.nanmax(finite)), 1e-3)
    mesh = ax.pcolormesh(x_e, y_e, np.clip(finite, -1.0, vmax), cmap="RdYlGn", shading="nearest",
                         norm=TwoSlopeNorm(vmin=-1.0, vcenter=0.0, vmax=vmax))
    ax.contour(x_e, y_e, finite, levels=[0.0], colors="k", linewidths=1.5)
    fig.colorbar(mesh, ax=ax, label="f (clipped at -1)")
    ax.set_title(f"f(x_s={start[0]:+.2f}, y_s={start[1]:+.2f}, x_e, y_e); black: f = 0")
    ax = axes[1]
    colors = plt.get_cmap("tab10").colors[: len(term_names)]
    cmap = ListedColormap(colors)
    ax.pcolormesh(
        x_e,
        y_e,
        limiting,
        cmap=cmap,
        norm=BoundaryNorm(np.arange(len(term_names) + 1) - 0.5, len(term_names)),
        shading="nearest",
    )
    ax.contour(x_e, y_e, finite, levels=[0.0], colors="k", linewidths=1.5)
    ax.legend(handles=[plt.Rectangle((0, 0), 1, 1, color=c) for c in colors], labels=list(term_names), fontsize=7,
              loc="upper right", framealpha=0.9)
    ax.set_title("limiting term (smallest normalised margin)")
    for ax in axes:
        _draw_sole(ax, (0.0, 0.0), oracle, color="k", lw=2)
        _draw_sole(ax, start, oracle, color="b", lw=1.5, ls="--")
        ax.annotate("support", (0.0, 0.0), ha="center", fontsize=8)
        ax.annotate("swing start", tuple(start), ha="center", fontsize=8, color="b")
        ax.set(xlabel="x_e [m]", ylabel="y_e [m]", aspect="equal")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_yaw_slice(s, term_names, oracle, path: str | Path) -> Path:
    """Turning steps (#15): f over landings (x_e, y_e) at each landing yaw (top row) with the term that limits it
    (bottom row), and over (x_e, theta_e) at one landing y_e (last column). ``s``: a
    :class:`pipeline.oracle.slice_file.YawSlice`."""
    from matplotlib.colors import BoundaryNorm, ListedColormap, TwoSlopeNorm

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    k = len(s.landing_yaws)
    fig, axes = plt.subplots(2, k + 1, figsize=(4.2 * (k + 1), 8.4), constrained_layout=True, squeeze=False)
    colors = plt.get_cmap("tab10").colors[: len(term_names)]
    cmap, bounds = ListedColormap(colors), BoundaryNorm(np.arange(len(term_names) + 1) - 0.5, len(term_names))
    panels = [(s.x_e, s.y_e, s.f[i], s.limiting[i], f"theta_e = {s.landing_yaws[i]:+.2f} rad", "y_e [m]")
              for i in range(k)]
    panels.append((s.x_e, s.yaws, s.yaw_f, s.yaw_limiting, f"y_e = {s.yaw_landing_y:.2f} m", "theta_e [rad]"))
    finite_all = np.concatenate([np.ravel(p[2]) for p in panels])
    vmax = max(float(np.nanmax(np.where(np.isfinite(finite_all), finite_all, np.nan))), 1e-3)
    norm = TwoSlopeNorm(vmin=-1.0, vcenter=0.0, vmax=vmax)
    for col, (gx, gy, f, limiting, title, ylabel) in enumerate(panels):
        finite = np.where(np.isfinite(f), f, np.nan)
        top, bottom = axes[0, col], axes[1, col]
        mesh = top.pcolormesh(gx, gy, np.clip(finite, -1.0, vmax), cmap="RdYlGn", shading="nearest", norm=norm)
        bottom.pcolormesh(gx, gy, limiting, cmap=cmap, norm=bounds, shading="nearest")
        for ax in (top, bottom):
            ax.contour(gx, gy, finite, levels=[0.0], colors="k", linewidths=1.5)
            ax.set(xlabel="x_e [m]", ylabel=ylabel)
        top.set_title(f"f, {title}")
        bottom.set_title(f"limiting term, {title}")
        if col < k:
            for ax in (top, bottom):
                ax.set_aspect("equal")
                _draw_sole(ax, (0.0, 0.0), oracle, color="k", lw=2)
                _draw_sole(ax, s.start[:2], oracle, s.start[2], color="b", lw=1.2, ls="--")
    fig.colorbar(mesh, ax=axes[0, :].tolist(), label="f (clipped at -1); black: f = 0", shrink=0.8)
    axes[1, -1].legend(handles=[plt.Rectangle((0, 0), 1, 1, color=c) for c in colors], labels=list(term_names),
                       fontsize=7, loc="upper right", framealpha=0.9)
    fig.suptitle(f"turning steps from the swing start (x_s, y_s, theta_s) = ({s.start[0]:+.2f} m, {s.start[1]:+.2f} m, "
                 f"{s.start[2]:+.2f} rad); support sole at the origin")
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_tree_slice(lower_nodes: np.ndarray, upper_nodes: np.ndarray, leaves: np.ndarray, X: np.ndarray, y: np.ndarray,
                    dims: tuple[int, int], fixed: dict[int, float], window: float, labels: tuple[str, str],
                    title: str, path: str | Path) -> Path:
    """Like the paper's Fig. 2 and 3: the leaf boxes that cut a 2-D slice, the negative and the positive samples.

    ``lower_nodes``/``upper_nodes`` (m, d) node boxes, ``leaves`` leaf ids; ``fixed`` {dim: value} defines the
    slice for d > 2 (leaves containing it are drawn, samples within ``window`` of it are shown).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    a, b = dims
    cut = np.ones(len(leaves), bool)
    near = np.ones(X.shape[0], bool)
    for k, v in fixed.items():
        cut &= (lower_nodes[leaves, k] <= v) & (v < upper_nodes[leaves, k])
        near &= np.abs(X[:, k] - v) <= window
    fig, axes = plt.subplots(1, 2, figsize=(13, 6), constrained_layout=True)
    for ax, sign, color, what in (
        (axes[0], False, "tab:red", "negative (infeasible)"),
        (axes[1], True, "tab:green", "positive (feasible)"),
    ):
        for leaf in leaves[cut]:
            lo, hi = lower_nodes[leaf], upper_nodes[leaf]
            ax.add_patch(plt.Rectangle((lo[a], lo[b]), hi[a] - lo[a], hi[b] - lo[b], fill=False, lw=0.4, color="0.4"))
        pick = near & ((y > 0) == sign)
        ax.scatter(X[pick, a], X[pick, b], s=4, c=color)
        ax.set(xlim=(lower_nodes[0, a], upper_nodes[0, a]), ylim=(lower_nodes[0, b], upper_nodes[0, b]),
               xlabel=labels[0], ylabel=labels[1], title=f"tree boxes and {what} samples ({int(pick.sum())})",
               aspect="equal")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_learning_curve(curve: list[dict], path: str | Path) -> Path:
    """Precision and recall of "feasible" answers against the number of training samples, tree vs baseline."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for key, label, style in (("tree", "tree + leaf models", "-o"), ("svc_uniform", "RBF SVC, uniform samples", "--s")):
        # the SVC at the samples it trained on ([model].baseline_max may cap them)
        n = [row.get("svc_samples", row["samples"]) if key == "svc_uniform" else row["samples"] for row in curve]
        ax.plot(n, [row[key]["precision"] for row in curve], style, color="tab:blue", label=f"precision, {label}")
        ax.plot(n, [row[key]["recall"] for row in curve], style, color="tab:orange", label=f"recall, {label}")
    ax.set(xlabel="training samples (f evaluations)", ylabel="rate on the test steps", ylim=(0, 1.02),
           title="feasible answers: precision (right when it says feasible) and recall")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_time_per_qp(times: dict[str, np.ndarray], walk: str, path: str | Path) -> Path:
    """Like the paper's Fig. 5: computation time of every QP along the walk, per solver (log scale)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    for name, t in times.items():
        ax.plot(np.arange(t.size) * 0.02, 1e3 * t, lw=0.8, label=name)
    ax.set(yscale="log", xlabel="time along the walk [s]", ylabel="time per QP [ms]", title=f"{walk}: time per QP")
    ax.legend(fontsize=7, ncol=3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_active_difference(exact: np.ndarray, diffs: dict[str, np.ndarray], walk: str, path: str | Path) -> Path:
    """Like the paper's Fig. 6: active constraints of the exact solution, and each PLDP's difference to it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True, constrained_layout=True)
    t = np.arange(exact.size) * 0.02
    axes[0].plot(t, exact, "k", lw=1)
    axes[0].set(ylabel="active (exact)", title=f"{walk}: active constraints")
    for name, d in diffs.items():
        if name.startswith("pldp"):
            axes[1].plot(t, d, lw=0.8, label=name)
    axes[1].set(xlabel="time along the walk [s]", ylabel="difference to exact")
    axes[1].legend(fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _sole_outline(x: float, y: float, yaw: float, sole_x, sole_y) -> np.ndarray:
    """(4, 2) the corners of the sole rectangle ``sole_x`` x ``sole_y`` (m, in the sole frame) at the pose (x, y,
    yaw), m."""
    local = np.array([[sole_x[0], sole_y[0]], [sole_x[1], sole_y[0]], [sole_x[1], sole_y[1]], [sole_x[0], sole_y[1]]])
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([x, y]) + local @ np.array([[c, s], [-s, c]])


def plot_footstep_plan(feet: np.ndarray, swing: np.ndarray, obstacles: np.ndarray, goal, sole_x, sole_y,
                       title: str, path: str | Path, com: np.ndarray | None = None,
                       zmp: np.ndarray | None = None, desired: np.ndarray | None = None,
                       yaw: np.ndarray | None = None, desired_yaw: np.ndarray | None = None) -> Path:
    """Top view of a footstep plan: obstacles (k, 4) as (xmin, ymin, xmax, ymax), every landing's sole rectangle
    (feet (s + 1, 2, 2) left/right positions after each step, turned by ``yaw`` (s + 1, 2) rad if given, swing (s,)
    the foot that moved), the feet's midpoint path and the goal, and if given the walked CoM and ZMP (K, 2) and the
    desired landings (s, 2) that were corrected to the drawn ones (their sole outlines too when ``desired_yaw``
    (s,) rad is given), m."""
    yaw = np.zeros(np.shape(feet)[:2]) if yaw is None else np.asarray(yaw)
    fig, ax = plt.subplots(figsize=(10, 5), constrained_layout=True)
    for xmin, ymin, xmax, ymax in np.reshape(obstacles, (-1, 4)):
        ax.add_patch(plt.Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, color="0.4", alpha=0.6))
    colors = ("tab:green", "tab:red")
    for foot in (0, 1):  # the start stance
        outline = _sole_outline(*feet[0, foot], yaw[0, foot], sole_x, sole_y)
        ax.add_patch(plt.Polygon(outline, closed=True, fill=False, lw=1.5, color=colors[foot], ls="--"))
    for i, foot in enumerate(swing):
        x, y = feet[i + 1, foot]
        outline = _sole_outline(x, y, yaw[i + 1, foot], sole_x, sole_y)
        ax.add_patch(plt.Polygon(outline, closed=True, fill=False, lw=1.2, color=colors[foot]))
        ax.annotate(str(i + 1), (x, y), fontsize=6, ha="center", va="center")
    mid = feet.mean(axis=1)
    ax.plot(mid[:, 0], mid[:, 1], "k-", lw=0.8, label="feet midpoint")
    if zmp is not None:
        ax.plot(zmp[:, 0], zmp[:, 1], color="tab:purple", lw=0.8, label="ZMP (walked, PLDP)")
    if com is not None:
        ax.plot(com[:, 0], com[:, 1], color="tab:orange", lw=1.5, label="CoM (walked, PLDP)")
    if desired is not None:
        landed = np.array([feet[i + 1, foot] for i, foot in enumerate(swing)])
        landed_yaw = np.array([yaw[i + 1, foot] for i, foot in enumerate(swing)])
        moved = np.linalg.norm(desired - landed, axis=1) > 1e-9
        if desired_yaw is not None:
            moved |= np.abs(np.asarray(desired_yaw) - landed_yaw) > 1e-9
            for i in np.flatnonzero(moved):
                ax.add_patch(plt.Polygon(_sole_outline(*desired[i], desired_yaw[i], sole_x, sole_y), closed=True,
                                         fill=False, lw=0.6, color="0.3", ls=":"))
        ax.plot(desired[moved, 0], desired[moved, 1], "kx", ms=6, label="desired landing (corrected)")
        for a, b in zip(desired[moved], landed[moved]):
            ax.annotate("", b, a, arrowprops={"arrowstyle": "->", "lw": 0.6})
    else:
        ax.plot(*goal, "b*", ms=12, label="goal")
    ax.plot([], [], color=colors[0], label="left sole")
    ax.plot([], [], color=colors[1], label="right sole")
    ax.set(xlabel="x [m]", ylabel="y [m]", title=title, aspect="equal")
    ax.autoscale_view()
    ax.legend(fontsize=7, loc="upper left")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
