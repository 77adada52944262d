"""Wall-time accounting per part of a computation, for the benchmarks (no cost when not asked for)."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator


@contextlib.contextmanager
def timed(timings: dict[str, float] | None, part: str) -> Iterator[None]:
    """Add the wall time of the block to ``timings[part]`` (s) when a dict is given."""
    if timings is None:
        yield
        return
    start = time.perf_counter()
    yield
    timings[part] = timings.get(part, 0.0) + time.perf_counter() - start
