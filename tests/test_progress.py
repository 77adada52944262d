"""The compilation notice (pipeline.progress.announce_compilation): once per process, only on a terminal, only
when numba really compiles."""

import io

import numba
import numpy as np
import pytest
from rich.console import Console

from pipeline.progress import COMPILING, announce_compilation


def _fresh_function():
    @numba.njit  # no cache: calling it compiles
    def twice(a):
        return 2.0 * a.sum()
    return twice


def test_one_line_on_a_terminal_at_the_first_compilation_only():
    out = io.StringIO()
    terminal = Console(file=out, force_terminal=True, width=400)
    announce_compilation(terminal)
    announce_compilation(terminal)  # registered once
    assert out.getvalue() == ""  # nothing compiled yet
    assert _fresh_function()(np.ones(3)) == 6.0
    assert _fresh_function()(np.ones(2)) == 4.0  # a second compilation: no second line
    assert out.getvalue().count(COMPILING) == 1


def test_nothing_off_a_terminal():
    out = io.StringIO()
    announce_compilation(Console(file=out, force_terminal=False))
    assert _fresh_function()(np.ones(3)) == 6.0
    assert out.getvalue() == ""


def test_not_on_a_pipe_even_where_rich_is_told_to_draw_colours(monkeypatch, capsys):
    # FORCE_COLOR makes rich's console call a pipe a terminal; the notice asks stderr itself (a pipe here: captured)
    monkeypatch.setenv("FORCE_COLOR", "1")
    from pipeline import progress

    monkeypatch.setattr(progress, "console", Console(stderr=True))  # built under FORCE_COLOR
    assert progress.console.is_terminal
    progress.announce_compilation()
    assert _fresh_function()(np.ones(3)) == 6.0
    assert COMPILING not in capsys.readouterr().err


class _CountingTree:
    """Leaf counts of a fixed tree, and how often the bar asked for them."""

    def __init__(self):
        self.walks = 0

    def frontier_leaves(self):
        self.walks += 1
        return np.arange(3)

    def leaves(self):
        self.walks += 1
        return np.arange(10)


def test_the_tree_bar_counts_leaves_at_most_every_quarter_second_and_at_the_end(monkeypatch):
    from pipeline import progress

    out = io.StringIO()
    monkeypatch.setattr(progress, "console", Console(file=out, force_terminal=True, width=200))
    clock = {"t": 100.0}
    monkeypatch.setattr(progress.time, "perf_counter", lambda: clock["t"])
    tree = _CountingTree()
    shown = []
    real_update = progress.Progress.update

    def spy(self, task, **fields):
        shown.append(fields)
        return real_update(self, task, **fields)

    monkeypatch.setattr(progress.Progress, "update", spy)
    with progress.tree_progress("refining f", 100) as update:
        for _ in range(99):  # 99 rounds of one sample, 1 ms apart: the first is shown, the rest within 0.25 s
            update(tree, 1)
            clock["t"] += 0.001
        assert tree.walks == 2
        # every round still moves the count and the rate; only the leaf counts wait
        assert [f["completed"] for f in shown] == list(range(1, 100))
        assert "frontier" in shown[0] and all("frontier" not in f for f in shown[1:])
        assert shown[-1]["rate"] == pytest.approx(99 / (98 * 0.001))
        clock["t"] += progress.SHOW_EVERY
        update(tree, 0)  # a quarter second later: shown again
        assert tree.walks == 4
        update(tree, 1)  # the last sample: shown at once
        assert tree.walks == 6
    assert "100/100" in out.getvalue() and "3 frontier, 7 regular" in out.getvalue()
