"""The compiled core of :func:`pipeline.planner.astar.plan` for a turning-step model (6-D: the soles' yaws).

The weighted A* of :mod:`pipeline.planner.search` with the soles' yaws in the state. Poses live on a lattice, so
that a transition is a function of a few integers and the model's answers can be kept in a table without
approximation: each sole's position is its start position plus integers times ``quantum`` m, and its yaw an
integer times ``yaw_step`` rad. Expanding a state places each lattice landing (dx, |dy|, k) in the support sole's
frame (mirrored for the right foot), rounds the landing's world position to the swing sole's position lattice
(so a landing lies up to ``quantum`` / 2 from the lattice's offset per axis: with the 0.17 m stance, not a
multiple of 2.5 cm, every lateral offset comes out 5 mm short at yaw 0) and gives it the support's yaw plus k yaw
steps (mirrored); the transition asked to the model is the exact turning
step (x_s, y_s, theta_s, x_e, y_e, theta_e) between the rounded poses. It depends only on the swing start's offset
from the support (integers), the support's yaw (an integer) and the foot, so it is asked once per such key.

The soles turn toward a target heading: the start's (0) until the feet's midpoint comes within ``blend`` m of
the goal along the distance field, then ``goal_yaw`` (without one, NaN, the soles stay at yaw 0). A landing
whose yaw is farther from the target than the farther of the two soles is not a candidate (nor asked), which
keeps the search from trying every way of twisting the feet. A landing is refused if its turned sole rectangle
overlaps an obstacle (the separating axis test on the four axes of the two rectangles). Cost: one per step, half
the swing sole's travel (m) and ``turn_weight`` per rad of its turn; heuristic: that of
:mod:`pipeline.planner.search` plus the turn still to make, as the steps it takes at least (the heading turns at
most ``max_turn`` yaw steps a step) times the search's weight; the goal also asks the stance's heading (the
soles' mean yaw) within ``yaw_tolerance`` of ``goal_yaw`` when that is finite.
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np
from numba import types

from pipeline.model.evaluator import value_one
from pipeline.planner.search import LEFT, RIGHT, _grow, _heuristic, field_at

_STATE_KEY = types.UniTuple(types.int64, 7)
_TABLE_KEY = types.UniTuple(types.int64, 5)


@numba.njit(cache=True, inline="always")
def _pose(cells, yaws, start, foot, quantum, yaw_step):  # pragma: no cover - compiled
    """(x, y, yaw) of ``foot`` of a state: its start position plus its cells times ``quantum``, its yaw index times
    ``yaw_step``."""
    return (start[foot, 0] + cells[foot, 0] * quantum, start[foot, 1] + cells[foot, 1] * quantum,
            yaws[foot] * yaw_step)


@numba.njit(cache=True)
def sole_overlaps(x, y, yaw, sole, obstacles):  # pragma: no cover - compiled
    """Whether the sole rectangle ``sole`` (xmin, xmax, ymin, ymax in the sole frame, m) at the pose (x, y, yaw)
    overlaps (with some area) any obstacle (4, o) (rows xmin, xmax, ymin, ymax): the separating axis test."""
    c, s = math.cos(yaw), math.sin(yaw)
    ox, oy = 0.5 * (sole[0] + sole[1]), 0.5 * (sole[2] + sole[3])
    hx, hy = 0.5 * (sole[1] - sole[0]), 0.5 * (sole[3] - sole[2])
    wx, wy = x + c * ox - s * oy, y + s * ox + c * oy  # the rectangle's centre
    ex, ey = abs(c) * hx + abs(s) * hy, abs(s) * hx + abs(c) * hy  # its half extents along x and y
    for o in range(obstacles.shape[1]):
        bx, by = 0.5 * (obstacles[0, o] + obstacles[1, o]), 0.5 * (obstacles[2, o] + obstacles[3, o])
        bhx, bhy = 0.5 * (obstacles[1, o] - obstacles[0, o]), 0.5 * (obstacles[3, o] - obstacles[2, o])
        dx, dy = bx - wx, by - wy
        if not (abs(dx) < ex + bhx and abs(dy) < ey + bhy):
            continue
        if not abs(c * dx + s * dy) < hx + abs(c) * bhx + abs(s) * bhy:
            continue
        if not abs(-s * dx + c * dy) < hy + abs(s) * bhx + abs(c) * bhy:
            continue
        return True
    return False


@numba.njit(cache=True, inline="always")
def _yaw_gap(yaw, target):  # pragma: no cover - compiled
    """|yaw - target| the short way round, rad."""
    return abs((yaw - target + np.pi) % (2 * np.pi) - np.pi)


@numba.njit(cache=True)
def search_turning(start, goal, goal_yaw, yaw_tolerance, lattice, quantum, yaw_step, turn_weight, turn_scale,
                   blend, obstacles, sole, origin, cell, distance, scale, goal_tolerance, max_expansions, threshold,
                   *kernel):  # pragma: no cover - compiled
    """Weighted A* from standing at ``start`` (2, 2) (left, right sole positions, m, both at yaw 0) toward ``goal``
    (2,) (and ``goal_yaw`` rad within ``yaw_tolerance`` if finite).

    ``lattice`` (L, 3) landings (dx, |dy| m, yaw steps k) in the support sole's frame; ``quantum`` m and
    ``yaw_step`` rad the pose lattice; ``turn_weight`` the cost per rad of a swing sole's turn; ``turn_scale`` the
    heuristic's weight per rad of heading still to turn (the search's weight over the most a step turns the
    heading); ``blend`` m: the soles turn toward the goal yaw within this distance of the goal (along the
    distance field), and keep yaw 0 farther away; ``obstacles`` (4, o)
    rows xmin, xmax, ymin, ymax; ``sole`` (4,) the sole rectangle; ``origin``, ``cell``, ``distance`` the
    heuristic's distance field, ``scale`` its weight over the stride; ``threshold`` the f_hat a transition must
    exceed; ``kernel`` the evaluator's tables (``Evaluator.kernel``).

    Returns (found state or -1, expansions, checks, states, cells (n, 2, 2) int, yaw steps (n, 2) int, next swing
    (n,), parent (n,) (-1 at the start states), cost (n,), step (n, 6) of the transition that reached each state,
    f_hat (n,)).
    """
    n_lattice = lattice.shape[0]
    capacity = 4096
    cells = np.empty((capacity, 2, 2), dtype=np.int64)
    yaws = np.empty((capacity, 2), dtype=np.int64)
    swing_of = np.empty(capacity, dtype=np.int64)
    parent = np.empty(capacity, dtype=np.int64)
    cost = np.empty(capacity)
    steps = np.empty((capacity, 6))
    values = np.empty(capacity)
    index = numba.typed.Dict.empty(_STATE_KEY, types.int64)
    table_of = numba.typed.Dict.empty(_TABLE_KEY, types.int64)
    table = np.empty((64, n_lattice))
    table_steps = np.empty((64, n_lattice, 6))
    table_cells = np.empty((64, n_lattice, 2), dtype=np.int64)
    heap = [(0.0, 0.0, 0.0, 0.0, 0.0)]
    heap.pop()
    counter = 0.0
    n = 0
    final = goal_yaw if goal_yaw == goal_yaw else 0.0  # the heading the stance must end with
    h0 = _heuristic(start[0, 0], start[0, 1], start[1, 0], start[1, 1], goal, origin, cell, distance, scale)
    h0 += turn_scale * _yaw_gap(0.0, final)
    for swing in (LEFT, RIGHT):
        cells[n] = 0
        yaws[n] = 0
        swing_of[n], parent[n], cost[n], values[n] = swing, -1, 0.0, np.nan
        steps[n] = np.nan
        index[(0, 0, 0, 0, 0, 0, swing)] = n
        heapq.heappush(heap, (h0, h0, counter, 0.0, float(n)))
        counter += 1.0
        n += 1
    expansions = checks = 0
    found = -1
    x = np.empty(6)
    while len(heap) > 0:
        entry = heapq.heappop(heap)
        g, s = entry[3], int(entry[4])
        if g > cost[s]:
            continue  # a stale entry: this state was reached more cheaply since
        swing = swing_of[s]
        lx, ly, lyaw = _pose(cells[s], yaws[s], start, LEFT, quantum, yaw_step)
        rx, ry, ryaw = _pose(cells[s], yaws[s], start, RIGHT, quantum, yaw_step)
        near = math.hypot(0.5 * (lx + rx) - goal[0], 0.5 * (ly + ry) - goal[1]) <= goal_tolerance
        if near and goal_yaw == goal_yaw:
            heading = 0.5 * (lyaw + ryaw)
            near = _yaw_gap(heading, goal_yaw) <= yaw_tolerance
        if near:
            found = s
            break
        if expansions >= max_expansions:
            break
        expansions += 1
        support = 1 - swing
        side = 1.0 if swing == LEFT else -1.0
        wx, wy, wyaw = _pose(cells[s], yaws[s], start, swing, quantum, yaw_step)
        # the soles keep the start's heading (0) until the feet's midpoint is within ``blend`` m of the goal (along
        # the distance field), then turn toward the goal yaw; never away from that target: no farther than the
        # farther of the two soles is (a function of the key below: the support's yaw, the swing sole's relative
        # to it, and whether the target is the goal yaw)
        near_goal = field_at(0.5 * (lx + rx), 0.5 * (ly + ry), origin, cell, distance) <= blend
        target = final if near_goal else 0.0
        away = max(_yaw_gap(yaws[s, support] * yaw_step, target), _yaw_gap(wyaw, target)) + 1e-9
        key = (cells[s, swing, 0] - cells[s, support, 0], cells[s, swing, 1] - cells[s, support, 1],
               yaws[s, support], yaws[s, swing] - yaws[s, support], swing + 2 * int(near_goal))
        if key in table_of:
            row = table_of[key]
        else:  # the transitions of this key, asked once: relative poses and landing cells (offsets) per landing
            row = len(table_of)
            table, table_steps, table_cells = _grow(table, row + 1), _grow(table_steps, row + 1), \
                _grow(table_cells, row + 1)
            sx, sy, syaw = _pose(cells[s], yaws[s], start, support, quantum, yaw_step)
            c, sn = math.cos(syaw), math.sin(syaw)
            x[0] = c * (wx - sx) + sn * (wy - sy)
            x[1] = side * (-sn * (wx - sx) + c * (wy - sy))
            x[2] = side * (wyaw - syaw)
            for j in range(n_lattice):
                k = yaws[s, support] + int(side * lattice[j, 2])
                if _yaw_gap(k * yaw_step, target) > away:  # a turn away: not asked
                    table[row, j] = -np.inf
                    continue
                px = sx + c * lattice[j, 0] - sn * side * lattice[j, 1]  # the landing in the world
                py = sy + sn * lattice[j, 0] + c * side * lattice[j, 1]
                ix = int(np.rint((px - start[swing, 0]) / quantum))  # rounded to the swing sole's lattice
                iy = int(np.rint((py - start[swing, 1]) / quantum))
                px, py = start[swing, 0] + ix * quantum, start[swing, 1] + iy * quantum
                x[3] = c * (px - sx) + sn * (py - sy)
                x[4] = side * (-sn * (px - sx) + c * (py - sy))
                x[5] = lattice[j, 2] * yaw_step
                table[row, j] = value_one(x, *kernel)
                table_steps[row, j] = x
                table_cells[row, j, 0] = ix - cells[s, support, 0]  # offsets from the support's cells
                table_cells[row, j, 1] = iy - cells[s, support, 1]
                checks += 1
            table_of[key] = row
        for j in range(n_lattice):
            v = table[row, j]
            if not v > threshold:
                continue
            k = yaws[s, support] + int(side * lattice[j, 2])
            ix, iy = cells[s, support, 0] + table_cells[row, j, 0], cells[s, support, 1] + table_cells[row, j, 1]
            px, py, pyaw = start[swing, 0] + ix * quantum, start[swing, 1] + iy * quantum, k * yaw_step
            if sole_overlaps(px, py, pyaw, sole, obstacles):
                continue
            c_new = cost[s] + 1.0 + 0.5 * math.hypot(px - wx, py - wy) + turn_weight * abs(pyaw - wyaw)
            nc = cells[s].copy()
            ny = yaws[s].copy()
            nc[swing, 0], nc[swing, 1], ny[swing] = ix, iy, k
            state_key = (nc[0, 0], nc[0, 1], nc[1, 0], nc[1, 1], ny[0], ny[1], 1 - swing)
            t = index[state_key] if state_key in index else -1
            if t >= 0 and not c_new < cost[t]:
                continue
            if t < 0:
                t = n
                n += 1
                if n > cells.shape[0]:
                    cells, yaws, swing_of, parent = _grow(cells, n), _grow(yaws, n), _grow(swing_of, n), \
                        _grow(parent, n)
                    cost, steps, values = _grow(cost, n), _grow(steps, n), _grow(values, n)
                index[state_key] = t
            cells[t], yaws[t] = nc, ny
            swing_of[t], parent[t], cost[t], values[t] = 1 - swing, s, c_new, v
            steps[t] = table_steps[row, j]
            if swing == LEFT:
                h = _heuristic(px, py, rx, ry, goal, origin, cell, distance, scale)
                heading = 0.5 * (pyaw + ryaw)
            else:
                h = _heuristic(lx, ly, px, py, goal, origin, cell, distance, scale)
                heading = 0.5 * (lyaw + pyaw)
            h += turn_scale * _yaw_gap(heading, final)  # the turn still to make, in steps at the most a step turns
            heapq.heappush(heap, (c_new + h, h, counter, c_new, float(t)))  # ties: nearer the goal first, then older
            counter += 1.0
    return (found, expansions, checks, n, cells[:n], yaws[:n], swing_of[:n], parent[:n], cost[:n], steps[:n],
            values[:n])
