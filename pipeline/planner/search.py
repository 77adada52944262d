"""The compiled core of :func:`pipeline.planner.astar.plan`: weighted A* over footstep transitions in one numba call.

The search of the module :mod:`pipeline.planner.astar` describes (states, lattice, cost, heuristic, tie-breaking),
with every step of it compiled: the open list is a binary heap (``heapq``) of (f, h, counter, g, state) entries,
states are numbered in the order they are first reached and found again by their lattice key (the sole positions
rounded to ``quantum`` and the next swing foot), and the model is asked through its compiled entry
(:func:`pipeline.model.evaluator.value_one`) once per swing-start offset, the answers kept in a table.
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np
from numba import types

from pipeline.model.evaluator import value_one

LEFT, RIGHT = 0, 1
_STATE_KEY = types.UniTuple(types.int64, 5)
_START_KEY = types.UniTuple(types.int64, 2)


@numba.njit(cache=True)
def _grow(a, size):  # pragma: no cover - compiled
    """``a`` with room for ``size`` rows along its first axis (doubled), its rows kept."""
    if size <= a.shape[0]:
        return a
    out = np.empty((max(size, 2 * a.shape[0]),) + a.shape[1:], dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True, inline="always")
def field_at(x, y, origin, cell, distance):  # pragma: no cover - compiled
    """The distance field (nx, ny) from ``origin`` (2,) by ``cell`` m at its cell nearest to (x, y), clipped to the
    grid, m."""
    i = min(max(int(np.rint((x - origin[0]) / cell)), 0), distance.shape[0] - 1)
    j = min(max(int(np.rint((y - origin[1]) / cell)), 0), distance.shape[1] - 1)
    return distance[i, j]


@numba.njit(cache=True)
def field_many(xy, origin, cell, distance):  # pragma: no cover - compiled
    """:func:`field_at` of points xy (k, 2), (k,)."""
    out = np.empty(xy.shape[0])
    for k in range(xy.shape[0]):
        out[k] = field_at(xy[k, 0], xy[k, 1], origin, cell, distance)
    return out


@numba.njit(cache=True, inline="always")
def _heuristic(lx, ly, rx, ry, goal, origin, cell, distance, scale):  # pragma: no cover - compiled
    """The weighted heuristic of the state whose soles are (lx, ly), (rx, ry): the distance field at the feet's
    midpoint, or the straight distance where the field is inf."""
    mx, my = 0.5 * (lx + rx), 0.5 * (ly + ry)
    around = field_at(mx, my, origin, cell, distance)
    if np.isfinite(around):
        return scale * around
    return scale * math.hypot(mx - goal[0], my - goal[1])


@numba.njit(cache=True, inline="always")
def _key(lx, ly, rx, ry, swing, quantum):  # pragma: no cover - compiled
    return (int(np.rint(lx / quantum)), int(np.rint(ly / quantum)), int(np.rint(rx / quantum)),
            int(np.rint(ry / quantum)), swing)


@numba.njit(cache=True)
def search(feet0, goal, lattice, quantum, grown, origin, cell, distance, scale, goal_tolerance, max_expansions,
           threshold, *kernel):  # pragma: no cover - compiled
    """Weighted A* from standing at ``feet0`` (2, 2) (left, right sole, m) toward ``goal`` (2,).

    ``lattice`` (L, 2) landing offsets (dx, |dy|); ``grown`` (4, o) the obstacles' bounds grown by the sole;
    ``origin``, ``cell``, ``distance`` the heuristic's distance field; ``scale`` its weight over the stride;
    ``threshold`` the f_hat a transition must exceed; ``kernel`` the evaluator's tables (``Evaluator.kernel``).

    Returns (found state or -1, expansions, checks, states, feet (n, 2, 2), next swing (n,), parent (n,) (-1 at
    the start states), cost (n,), step (n, 4) of the transition that reached each state, f_hat (n,)).
    """
    n_lattice = lattice.shape[0]
    capacity = 4096
    feet = np.empty((capacity, 2, 2))
    swing_of = np.empty(capacity, dtype=np.int64)
    parent = np.empty(capacity, dtype=np.int64)
    cost = np.empty(capacity)
    steps = np.empty((capacity, 4))
    values = np.empty(capacity)
    index = numba.typed.Dict.empty(_STATE_KEY, types.int64)
    table_of = numba.typed.Dict.empty(_START_KEY, types.int64)
    table = np.empty((64, n_lattice))
    heap = [(0.0, 0.0, 0.0, 0.0, 0.0)]
    heap.pop()
    counter = 0.0
    n = 0
    for swing in (LEFT, RIGHT):
        feet[n] = feet0
        swing_of[n], parent[n], cost[n], values[n] = swing, -1, 0.0, np.nan
        steps[n] = np.nan
        index[_key(feet0[0, 0], feet0[0, 1], feet0[1, 0], feet0[1, 1], swing, quantum)] = n
        h0 = _heuristic(feet0[0, 0], feet0[0, 1], feet0[1, 0], feet0[1, 1], goal, origin, cell, distance, scale)
        heapq.heappush(heap, (h0, h0, counter, 0.0, float(n)))
        counter += 1.0
        n += 1
    expansions = checks = 0
    found = -1
    free = np.empty(n_lattice, dtype=np.bool_)
    world = np.empty((n_lattice, 2))
    x = np.empty(4)
    while len(heap) > 0:
        entry = heapq.heappop(heap)
        g, s = entry[3], int(entry[4])
        if g > cost[s]:
            continue  # a stale entry: this state was reached more cheaply since
        f = feet[s]
        swing = swing_of[s]
        if math.hypot(0.5 * (f[0, 0] + f[1, 0]) - goal[0], 0.5 * (f[0, 1] + f[1, 1]) - goal[1]) <= goal_tolerance:
            found = s
            break
        if expansions >= max_expansions:
            break
        expansions += 1
        sx, sy = f[1 - swing, 0], f[1 - swing, 1]
        side = 1.0 if swing == LEFT else -1.0
        any_free = False
        for j in range(n_lattice):
            wx, wy = sx + lattice[j, 0] * 1.0, sy + lattice[j, 1] * side
            world[j, 0], world[j, 1] = wx, wy
            hit = False
            for o in range(grown.shape[1]):
                if grown[0, o] < wx < grown[1, o] and grown[2, o] < wy < grown[3, o]:
                    hit = True
                    break
            free[j] = not hit
            any_free = any_free or not hit
        if not any_free:
            continue
        rx, ry = (f[swing, 0] - sx) * 1.0, (f[swing, 1] - sy) * side
        start_key = (int(np.rint(rx / quantum)), int(np.rint(ry / quantum)))
        if start_key in table_of:
            row = table_of[start_key]
        else:  # the transitions from this swing-start offset, asked once
            row = len(table_of)
            table = _grow(table, row + 1)
            x[0], x[1] = rx, ry
            for j in range(n_lattice):
                x[2], x[3] = lattice[j, 0], lattice[j, 1]
                table[row, j] = value_one(x, *kernel)
            table_of[start_key] = row
            checks += n_lattice
        for j in range(n_lattice):
            v = table[row, j]
            if not (free[j] and v > threshold):
                continue
            nf = f.copy()
            nf[swing, 0], nf[swing, 1] = world[j, 0], world[j, 1]
            c = cost[s] + 1.0 + 0.5 * math.hypot(world[j, 0] - f[swing, 0], world[j, 1] - f[swing, 1])
            key = _key(nf[0, 0], nf[0, 1], nf[1, 0], nf[1, 1], 1 - swing, quantum)
            t = index[key] if key in index else -1
            if t >= 0 and not c < cost[t]:
                continue
            if t < 0:
                t = n
                n += 1
                if n > feet.shape[0]:
                    feet, swing_of, parent = _grow(feet, n), _grow(swing_of, n), _grow(parent, n)
                    cost, steps, values = _grow(cost, n), _grow(steps, n), _grow(values, n)
                index[key] = t
            feet[t] = nf
            swing_of[t], parent[t], cost[t], values[t] = 1 - swing, s, c, v
            steps[t, 0], steps[t, 1], steps[t, 2], steps[t, 3] = rx, ry, lattice[j, 0], lattice[j, 1]
            h = _heuristic(nf[0, 0], nf[0, 1], nf[1, 0], nf[1, 1], goal, origin, cell, distance, scale)
            heapq.heappush(heap, (c + h, h, counter, c, float(t)))  # ties: nearer the goal first, then older
            counter += 1.0
    return found, expansions, checks, n, feet[:n], swing_of[:n], parent[:n], cost[:n], steps[:n], values[:n]
