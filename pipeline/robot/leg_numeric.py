"""Numeric inverse kinematics of one six-joint leg, for legs outside the closed form (hip axes that do not meet,
tilted joint frames: Unitree G1), compiled and vectorised over the ticks of a trajectory.

Levenberg-Marquardt on the six joint angles with the geometric Jacobian of the chain in the base frame: position
error of the sole (m) and the rotation error vee((R R_target^T - R_target R^T) / 2) (rad, the sine of the angle
about its axis: zero exactly where R = R_target). Steps are capped at ``MAX_STEP`` and the knee keeps its side: at
its bound (straight) it is held there while the descent pushes it further, and the five other joints move on. A
target out of reach therefore ends at the closest pose of the straight leg, found when an accepted step no longer
shrinks the squared error by a relative ``STALL``; its remaining error is reported as the overreach (as the closed
form's clamped knee does). Each tick starts from the previous tick's solution (``sequential``) or from its own
previous solution (the tick-by-tick CoM correction of :meth:`pipeline.robot.kinematics.LegSolver.track_com` moves
the base by micrometres between calls, after an extrapolated first guess), so one or two iterations usually reach
``TOLERANCE``. The chain is evaluated from the joints' (cos, sin), computed once per trial pose and
kept with the angles, so a pose is never sent through the trigonometric functions twice.
"""

from __future__ import annotations

import numba
import numpy as np

VERSION = 3
"""Version of this IK's numerics, recorded with every sample it walks (``RobotModel.leg_ik``). 1: g1_step 0.1.0's
(the knee clamped, 50 iterations on a target out of reach, the CoM corrected over the whole trajectory); 3: the knee
held at its bound, ``STALL``, a stalled tick tried again from a bent knee, the CoM corrected tick by tick
(:meth:`pipeline.robot.kinematics.LegSolver.track_com`). 2 was an unreleased step between them."""
TOLERANCE = 1e-12
"""m and rad: a tick is solved when both sole errors are below this (the closed form's 1e-15 m is not reachable by
iteration; 1e-12 m is far below every margin of f)."""
MAX_ITERATIONS = 50
DAMPING = 1e-12
"""Smallest Levenberg-Marquardt damping of the normal equations, m^2 (the Jacobian's squared singular values of a
walking leg are 1e-3 or more); it grows tenfold while a step fails to shrink the error, up to ``MAX_DAMPING``."""
MAX_DAMPING = 1e4
MAX_STEP = 0.2
"""rad, the largest change of one joint in one iteration: no jump to another branch of the leg."""
KNEE = 3
"""Index of the knee among the six joints; it keeps the sign of its warm start (the reference posture's bend), so
a stretched leg stops straight instead of folding the other way."""
UNREACHED_ITERATIONS = 2
"""Levenberg-Marquardt steps of a tick that its first solve found out of reach (solved again without ``retry``)
each time the CoM correction moves its base: its pose follows, continuous, without converging again to the closest
pose."""
RETRY_BEND = 0.2
"""rad: a tick whose knee stalled straight short of its target is tried again from the same pose with the knee bent
by this much. At a straight knee the leg's length is stationary in the knee angle (its first derivative is zero),
so no step of the descent bends it back for a target that has come within reach."""
STALL = 1e-6
"""An accepted step that shrinks the squared error by less than this fraction ends the tick: the closest pose of a
target out of reach, its squared error within about 1e-3 of the least (measured: 5e-4, 5 um of a 2 cm miss, where
the knee creeps to straight; 1e-12 costs 2-3 times more iterations on such ticks). A reachable target's error falls
quadratically, by orders of magnitude per step."""


@numba.njit(cache=True)
def _chain(cs6, chain_rot, chain_pos, axes, tip_rot, tip_pos, origins, dirs, rot, tmp, out_rot,
           out_pos):  # pragma: no cover - compiled
    """Sole rotation ``out_rot`` (3, 3) and position ``out_pos`` (3,) of the chain whose joint j turns by the angle
    of (cos, sin) ``cs6[j]`` (6, 2), in the base frame; the joint origins (6, 3) and axes (6, 3) into ``origins``,
    ``dirs`` (``rot``, ``tmp``: scratch)."""
    px, py, pz = 0.0, 0.0, 0.0
    for a in range(3):
        for b in range(3):
            rot[a, b] = 1.0 if a == b else 0.0
    for j in range(6):
        t = chain_pos[j]
        px += rot[0, 0] * t[0] + rot[0, 1] * t[1] + rot[0, 2] * t[2]
        py += rot[1, 0] * t[0] + rot[1, 1] * t[1] + rot[1, 2] * t[2]
        pz += rot[2, 0] * t[0] + rot[2, 1] * t[1] + rot[2, 2] * t[2]
        g = chain_rot[j]
        for a in range(3):
            for b in range(3):
                tmp[a, b] = rot[a, 0] * g[0, b] + rot[a, 1] * g[1, b] + rot[a, 2] * g[2, b]
        ax = axes[j]
        origins[j, 0], origins[j, 1], origins[j, 2] = px, py, pz
        for a in range(3):
            dirs[j, a] = tmp[a, ax]
        c, s = cs6[j, 0], cs6[j, 1]
        u, v = (ax + 1) % 3, (ax + 2) % 3  # R_axis turns the (u, v) plane: columns u, v mix, column ax stays
        for a in range(3):
            rot[a, ax] = tmp[a, ax]
            rot[a, u] = tmp[a, u] * c + tmp[a, v] * s
            rot[a, v] = -tmp[a, u] * s + tmp[a, v] * c
    for a in range(3):
        out_pos[a] = (px, py, pz)[a] + rot[a, 0] * tip_pos[0] + rot[a, 1] * tip_pos[1] + rot[a, 2] * tip_pos[2]
        for b in range(3):
            out_rot[a, b] = rot[a, 0] * tip_rot[0, b] + rot[a, 1] * tip_rot[1, b] + rot[a, 2] * tip_rot[2, b]


@numba.njit(cache=True)
def _errors(sole_rot, sole_pos, target_rot, target_pos, err):  # pragma: no cover - compiled
    for a in range(3):
        err[a] = sole_pos[a] - target_pos[a]
    # E = R R_t^T, E[a, b] = sum_c R[a, c] R_t[b, c]: the vee of its skew part
    for i, (a, b) in enumerate(((2, 1), (0, 2), (1, 0))):
        v = 0.0
        for c in range(3):
            v += sole_rot[a, c] * target_rot[b, c] - sole_rot[b, c] * target_rot[a, c]
        err[3 + i] = 0.5 * v
    worst = 0.0
    for a in range(6):
        worst = max(worst, abs(err[a]))
    return worst


@numba.njit(cache=True)
def _square(err):  # pragma: no cover - compiled
    v = 0.0
    for a in range(6):
        v += err[a] * err[a]
    return v


@numba.njit(cache=True)
def _solve_spd(a, b, x):  # pragma: no cover - compiled
    """x with a x = b for a symmetric positive definite (6, 6) ``a`` (Cholesky; ``a`` is overwritten by its
    factor, with the reciprocals of its diagonal on the diagonal: six divisions instead of 27)."""
    n = b.size
    low = a
    for i in range(n):
        for j in range(i + 1):
            s = a[i, j]
            for k in range(j):
                s -= low[i, k] * low[j, k]
            low[i, j] = 1.0 / np.sqrt(max(s, 1e-300)) if i == j else s * low[j, j]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= low[i, k] * x[k]
        x[i] = s * low[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= low[k, i] * x[k]
        x[i] = s * low[i, i]


def numeric_scratch() -> tuple:
    """Work arrays of :func:`leg_ik_numeric_into`, made once by the caller (not per call: a tick-by-tick caller
    would spend more time allocating them than solving)."""
    return (np.empty(6), np.empty(6), np.empty(6), np.empty((6, 3)), np.empty((6, 3)), np.empty((6, 6)),
            np.empty((6, 6)), np.empty(6), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3),
            np.empty((3, 3)), np.empty(3), np.empty(6), np.empty((6, 2)), np.empty((6, 2)), np.empty(6),
            np.empty((6, 2)))


@numba.njit(cache=True)
def _descend(th, th_cs, target_rot, target_pos, chain_rot, chain_pos, axes, tip_rot, tip_pos, knee_sign, iterations,
             work):  # pragma: no cover - compiled
    """Levenberg-Marquardt from the angles ``th`` (6,) with (cos, sin) ``th_cs`` (6, 2), both updated in place, to
    the target (base frame), at most ``iterations`` steps; returns the largest error component (m or rad) and the
    squared error of the end pose."""
    _, err, step, origins, dirs, jac, normal, rhs, scratch, tmp, rot, pos, _, _, trial, _, trial_cs, _, _ = work
    _chain(th_cs, chain_rot, chain_pos, axes, tip_rot, tip_pos, origins, dirs, scratch, tmp, rot, pos)
    worst = _errors(rot, pos, target_rot, target_pos, err)
    size = _square(err)
    damping = DAMPING
    for _ in range(iterations):
        if worst <= TOLERANCE:
            break
        for j in range(6):
            lx, ly, lz = pos[0] - origins[j, 0], pos[1] - origins[j, 1], pos[2] - origins[j, 2]
            ax, ay, az = dirs[j, 0], dirs[j, 1], dirs[j, 2]
            jac[0, j], jac[1, j], jac[2, j] = ay * lz - az * ly, az * lx - ax * lz, ax * ly - ay * lx
            jac[3, j], jac[4, j], jac[5, j] = ax, ay, az
        for i in range(6):
            rhs[i] = 0.0
            for r in range(6):
                rhs[i] += jac[r, i] * err[r]
        # The knee at its bound (the clamp below writes exactly 0.0), with the descent (-rhs) pushing it across:
        # held there, the others move on.
        held = knee_sign != 0.0 and th[KNEE] == 0.0 and knee_sign * rhs[KNEE] > 0.0
        if held:
            for r in range(6):
                jac[r, KNEE] = 0.0
            rhs[KNEE] = 0.0
        accepted = stalled = False
        while damping <= MAX_DAMPING:  # Levenberg-Marquardt: a step that does not shrink the error is refused
            for i in range(6):
                for j in range(i + 1):
                    v = 0.0
                    for r in range(6):
                        v += jac[r, i] * jac[r, j]
                    normal[i, j] = normal[j, i] = v
                normal[i, i] += damping
            if held:
                normal[KNEE, KNEE] = 1.0
            _solve_spd(normal, rhs, step)
            largest = 0.0
            for j in range(6):
                largest = max(largest, abs(step[j]))
            scale = MAX_STEP / largest if largest > MAX_STEP else 1.0
            for j in range(6):
                trial[j] = th[j] - scale * step[j]
            if knee_sign * trial[KNEE] < 0.0:  # stay on the reference posture's knee branch
                trial[KNEE] = 0.0
            for j in range(6):
                trial_cs[j, 0], trial_cs[j, 1] = np.cos(trial[j]), np.sin(trial[j])
            _chain(trial_cs, chain_rot, chain_pos, axes, tip_rot, tip_pos, origins, dirs, scratch, tmp, rot, pos)
            worst_trial = _errors(rot, pos, target_rot, target_pos, err)
            size_trial = _square(err)
            if size_trial < size:
                accepted = True
                stalled = size - size_trial <= STALL * size
                for j in range(6):
                    th[j] = trial[j]
                    th_cs[j, 0], th_cs[j, 1] = trial_cs[j, 0], trial_cs[j, 1]
                worst, size = worst_trial, size_trial
                damping = max(DAMPING, 0.1 * damping)
                break
            damping *= 10.0
        if stalled or not accepted:  # no step shrinks the error (enough): the closest pose from this start
            break
    return worst, size


@numba.njit(cache=True)
def leg_ik_numeric_into(base_pos, base_rot, sole_pos, sole_rot, chain_rot, chain_pos, axes, tip_rot, tip_pos,
                        columns, theta, sequential, knee_sign, reference, retry, cs, side, overreach, first, stop,
                        work):  # pragma: no cover - compiled
    """Numeric IK of one leg at the ticks first <= k < stop: angles into ``theta`` (n, 6) (also the warm start), their
    (cos, sin) into ``cs[:, columns]`` and the remaining sole error (0 when solved, else its largest component, m or
    rad) into ``overreach[:, side]``.

    ``sequential``: tick k starts from tick k - 1's solution (tick 0 from ``theta[0]``), else from ``theta[k]``; the
    start's (cos, sin) are read from ``cs``, which must hold those of ``theta`` (the caller initialises both from
    one posture; this function keeps them together). ``knee_sign``: the side the knee keeps (+1 or -1, the
    reference posture's; 0: free). With ``retry``, a tick that does not reach its target from its warm start is
    solved again, unless its sole is beyond the links laid end to end, and keeps the closer of the two poses: from
    the stalled pose with the knee bent by ``RETRY_BEND`` when it stalled straight (a straight knee cannot bend back
    for a target within reach), else from ``reference`` (6,) (the reference posture's legs). The
    other ticks keep their values. ``work``: :func:`numeric_scratch`.
    """
    th, target_rot, target_pos, th_cs, best, best_cs = work[0], work[12], work[13], work[15], work[17], work[18]
    # No pose puts the sole farther from the first joint's origin (fixed in the base frame) than the chain's links
    # laid end to end: beyond that a tick is out of reach from any start, and is not tried again.
    reach = np.sqrt(tip_pos[0] ** 2 + tip_pos[1] ** 2 + tip_pos[2] ** 2)
    for j in range(1, 6):
        reach += np.sqrt(chain_pos[j, 0] ** 2 + chain_pos[j, 1] ** 2 + chain_pos[j, 2] ** 2)
    for k in range(first, stop):
        start = k - 1 if sequential and k > 0 else k
        for j in range(6):
            th[j] = theta[start, j]
            th_cs[j, 0], th_cs[j, 1] = cs[start, columns[j], 0], cs[start, columns[j], 1]
        for a in range(3):  # the target in the base frame: R_b^T R_s, R_b^T (p_s - p_b)
            target_pos[a] = base_rot[k, 0, a] * (sole_pos[k, 0] - base_pos[k, 0]) \
                + base_rot[k, 1, a] * (sole_pos[k, 1] - base_pos[k, 1]) \
                + base_rot[k, 2, a] * (sole_pos[k, 2] - base_pos[k, 2])
            for b in range(3):
                target_rot[a, b] = base_rot[k, 0, a] * sole_rot[k, 0, b] + base_rot[k, 1, a] * sole_rot[k, 1, b] \
                    + base_rot[k, 2, a] * sole_rot[k, 2, b]
        # a tick found out of reach by its first solve (``retry``), solved again after its base moved by
        # micrometres: a few steps keep its pose continuous, converging it costs dozens
        cap = MAX_ITERATIONS if retry or overreach[k, side] == 0.0 else UNREACHED_ITERATIONS
        worst, size = _descend(th, th_cs, target_rot, target_pos, chain_rot, chain_pos, axes, tip_rot, tip_pos,
                               knee_sign, cap, work)
        far = (target_pos[0] - chain_pos[0, 0]) ** 2 + (target_pos[1] - chain_pos[0, 1]) ** 2 \
            + (target_pos[2] - chain_pos[0, 2]) ** 2 > reach * reach
        if retry and worst > TOLERANCE and not far:  # again from a bent knee; the closer pose is kept
            straight = th[KNEE] == 0.0
            for j in range(6):
                best[j], best_cs[j, 0], best_cs[j, 1] = th[j], th_cs[j, 0], th_cs[j, 1]
                if not straight:
                    th[j] = reference[j]
                    th_cs[j, 0], th_cs[j, 1] = np.cos(reference[j]), np.sin(reference[j])
            if straight:  # the stalled pose with its knee bent: the saddle of the straight knee left behind
                th[KNEE] = knee_sign * RETRY_BEND
                th_cs[KNEE, 0], th_cs[KNEE, 1] = np.cos(th[KNEE]), np.sin(th[KNEE])
            worst_again, size_again = _descend(th, th_cs, target_rot, target_pos, chain_rot, chain_pos, axes, tip_rot,
                                               tip_pos, knee_sign, np.int64(MAX_ITERATIONS), work)
            if size_again < size:
                worst = worst_again
            else:
                for j in range(6):
                    th[j], th_cs[j, 0], th_cs[j, 1] = best[j], best_cs[j, 0], best_cs[j, 1]
        overreach[k, side] = worst if worst > TOLERANCE else 0.0
        for j in range(6):
            theta[k, j] = th[j]
            c, s = th_cs[j, 0], th_cs[j, 1]
            unit = 1.5 - 0.5 * (c * c + s * s)  # onto the unit circle: a start extrapolated by products drifts
            cs[k, columns[j], 0], cs[k, columns[j], 1] = c * unit, s * unit
