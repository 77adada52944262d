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
    for (x, y), label in (((0.0, 0.0), "support (right)"), (tuple(traj.step[:2]), "swing start"), (tuple(traj.step[2:]), "swing landing")):
        ax.add_patch(plt.Rectangle((x - foot_l / 2, y - foot_w / 2), foot_l, foot_w, fill=False, lw=1.5))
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
