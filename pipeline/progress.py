"""Progress bars for long stages (rich), shared by the CLI and ``dvc repro``."""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Iterator

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

console = Console(stderr=True)

SHOW_EVERY = 0.25
"""Seconds between two redraws of a bar's figures that cost a pass over a tree (:func:`tree_progress`)."""
COMPILING = "compiling for this machine: once, a minute or two (numba caches it)"
_announcing: set[int] = set()


def announce_compilation(target: Console | None = None) -> None:
    """Print :data:`COMPILING` on ``target`` when this process starts compiling numba code, once. By default on the
    console of the progress bars, and only when stderr is a terminal itself (not a pipe or a log, even where
    ``FORCE_COLOR`` or ``TTY_COMPATIBLE`` make rich draw colours there); a given ``target`` prints when it is a
    terminal. Loading compiled code from numba's cache compiles nothing and prints nothing, so the line shows on a
    fresh machine, where a first ``blink f`` was silent for a minute. Never raises: a notice must not stop a
    command (numba's event API is in its developer manual, not its user reference)."""
    if target is None:
        if not sys.stderr.isatty():
            return
        target = console
    if not target.is_terminal or id(target) in _announcing:
        return
    try:
        from numba.core import event

        class Notice(event.Listener):
            said = False

            def on_start(self, _event) -> None:
                if not self.said:
                    self.said = True
                    with contextlib.suppress(Exception):
                        target.print(COMPILING, style="dim", markup=False, highlight=False)

            def on_end(self, _event) -> None:
                pass

        event.register("numba:compile", Notice())
        _announcing.add(id(target))
    except Exception:  # an older or newer numba without this API: no notice
        pass


@contextlib.contextmanager
def sample_progress(description: str, total: int, already: int = 0) -> Iterator[Callable]:
    """A bar over ``total`` samples; yields ``update(batch)`` that adds a FeasibilityBatch.

    The bar shows samples/s and the running share of feasible samples (of this run's samples).
    """
    stats = {"n": 0, "feasible": 0, "errors": 0, "start": time.perf_counter()}
    columns = [
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]:>7.1f} samples/s"),
        TextColumn("feasible {task.fields[share]:5.1%}"),
        TextColumn("errors {task.fields[errors]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    ]
    with Progress(*columns, console=console) as bar:
        task = bar.add_task(description, total=total, completed=already, rate=0.0, share=0.0, errors=0)

        def update(batch) -> None:
            stats["n"] += len(batch)
            stats["feasible"] += int(np.count_nonzero(batch.f > 0))
            stats["errors"] += int(np.count_nonzero(batch.status != 0))
            elapsed = max(time.perf_counter() - stats["start"], 1e-9)
            bar.update(task, advance=len(batch), rate=stats["n"] / elapsed,
                       share=stats["feasible"] / max(stats["n"], 1), errors=stats["errors"])

        yield update


@contextlib.contextmanager
def tree_progress(description: str, total: int) -> Iterator[Callable]:
    """A bar over ``total`` new samples showing frontier/regular leaf counts and samples/s; yields
    ``update(tree, n_new)``."""
    start = time.perf_counter()
    columns = [
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]:>7.1f} samples/s"),
        TextColumn("leaves: {task.fields[frontier]} frontier, {task.fields[regular]} regular"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    ]
    with Progress(*columns, console=console) as bar:
        task = bar.add_task(description, total=total, rate=0.0, frontier=0, regular=0)
        done = {"n": 0, "counted": -np.inf}

        def update(tree, n_new: int) -> None:
            done["n"] += n_new
            now = time.perf_counter()
            counts = {}
            # Counting the leaves walks every node: at most every SHOW_EVERY s, and at the end, not every round.
            if now - done["counted"] >= SHOW_EVERY or done["n"] >= total:
                done["counted"] = now
                frontier = len(tree.frontier_leaves())
                counts = {"frontier": frontier, "regular": len(tree.leaves()) - frontier}
            bar.update(task, completed=min(done["n"], total), rate=done["n"] / max(now - start, 1e-9), **counts)

        yield update


@contextlib.contextmanager
def gate_progress(description: str, max_leaves: int, target: float) -> Iterator[Callable]:
    """A bar over the gate's boxes (at most ``max_leaves``; the gate usually stops before, on its ``target``)
    showing the share of the step box still uncertain against ``target``; yields ``update(leaves, uncertain)``. The
    bar appears at the first update: the work before the gate (a classifier's cross-validation) shows none."""
    columns = [
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("boxes, uncertain {task.fields[uncertain]:6.1%} of the box (target {task.fields[target]:.1%})"),
        TimeElapsedColumn(),
    ]
    bar = Progress(*columns, console=console)
    task = None

    def update(leaves: int, uncertain: float) -> None:
        nonlocal task
        if task is None:
            bar.start()
            task = bar.add_task(description, total=max_leaves, uncertain=uncertain, target=target)
        bar.update(task, completed=min(leaves, max_leaves), uncertain=uncertain)

    try:
        yield update
    finally:
        if task is not None:
            bar.stop()
