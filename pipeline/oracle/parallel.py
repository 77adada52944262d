"""Parallel evaluation of f: joblib across local cores (loky), or a dask.distributed cluster.

Work is split into chunks of steps; each task evaluates one chunk in a worker. Robot model, collision hulls and
preview gains are built once per worker process (``lru_cache`` in the library), never shipped: only numpy arrays
cross process boundaries. Results are returned per chunk, in completion order, with the chunk index, so callers
can commit each finished chunk atomically (see :mod:`pipeline.sampling.uniform`).
"""

from __future__ import annotations

import atexit
import concurrent.futures
import contextlib
import functools
import itertools
import os
import queue
import signal
from collections.abc import Iterable, Iterator

import joblib
import numpy as np
from joblib.externals.loky import ProcessPoolExecutor

from pipeline.oracle.feasibility import FeasibilityBatch, evaluate
from pipeline.params import GaitParams, OracleParams
from pipeline.signals import before_exit

BACKENDS = ("loky", "dask")


def _evaluate_chunk(index: int, steps: np.ndarray, gait: GaitParams, oracle: OracleParams, robot: str):
    # One BLAS thread per worker: the work is many small products, and workers already fill the cores.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    return index, evaluate(steps, gait, oracle, robot)


_POOLS: dict[int, ProcessPoolExecutor] = {}
IN_FLIGHT = 4
"""Chunks per worker :func:`evaluate_chunks` keeps handed to the pool at a time."""


def _pool(workers: int) -> ProcessPoolExecutor:
    """A process pool of ``workers`` local workers, started once per process and reused by every call; its
    workers are killed when the command's main function ends (normally, by an exception, or by SystemExit from a
    signal handler such as the CLI's for SIGTERM: :func:`pipeline.signals.before_exit`), so none is left computing
    a chunk nobody will read. loky's own exit hook, which runs before any ``atexit`` hook, would wait for every
    chunk still queued or running (the ``atexit`` registration is only a fallback, see :func:`_kill`)."""
    pool = _POOLS.get(workers)
    flags = getattr(pool, "_flags", None)
    if pool is None or flags is None or flags.broken is not None or flags.shutdown:  # a dead worker breaks a pool
        pool = _POOLS[workers] = ProcessPoolExecutor(max_workers=workers)
        kill = functools.partial(_kill, pool)
        before_exit(kill)
        atexit.register(kill)
    return pool


def _kill(pool: ProcessPoolExecutor) -> None:
    """SIGKILL to the pool's workers, then its shutdown: its thread finds the pool broken and gives up every chunk
    left. Not ``shutdown(kill_workers=True)``: loky's thread then sets an exception on every future still pending,
    and one cancelled already (:func:`evaluate_chunks` cancels its own when it stops) raises InvalidStateError and
    ends that thread before it kills the workers, which the interpreter's exit then waits for (measured: every
    SIGTERM of a `blink sample` took the 10 s grace of :mod:`pipeline.signals`). The ``atexit`` registration is a
    fallback only: it runs after loky's exit hook, which waits for the work queued."""
    for process in list(getattr(pool, "_processes", {}).values()):
        if process.exitcode is None:  # never a pid already reaped (and perhaps reused)
            with contextlib.suppress(OSError):
                os.kill(process.pid, signal.SIGKILL)
    pool.shutdown(wait=False)


def check_backend(backend: str, scheduler: str | None) -> None:
    """``ValueError`` unless ``backend`` can run here: loky, or dask with dask.distributed and a scheduler."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if backend == "dask":
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise ValueError("the dask backend needs dask.distributed: pip install 'blink[dask]'") from None
        if not scheduler:
            raise ValueError("the dask backend needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")


@contextlib.contextmanager
def _backend(backend: str, scheduler: str | None) -> Iterator[None]:
    check_backend(backend, scheduler)
    if backend == "loky":
        yield
        return
    from dask.distributed import Client

    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"cannot reach the dask scheduler at {scheduler}: {exc}") from None
    try:
        with joblib.parallel_backend("dask"):
            yield
    finally:
        client.close()


def evaluate_chunks(
    chunks: Iterable[tuple[int, np.ndarray]],
    gait: GaitParams,
    oracle: OracleParams,
    *,
    jobs: int = 1,
    backend: str = "loky",
    scheduler: str | None = None,
    robot: str = "talos",
) -> Iterator[tuple[int, FeasibilityBatch]]:
    """Evaluate ``(index, steps (m, 4))`` chunks; yield ``(index, FeasibilityBatch)`` as chunks finish.

    ``jobs`` workers on the local machine (loky), or the workers of the dask cluster at ``scheduler``. With
    ``jobs == 1`` and the local backend everything runs in this process.
    """
    chunks = list(chunks)
    check_backend(backend, scheduler)
    if backend == "loky" and jobs == 1:
        for index, steps in chunks:
            yield _evaluate_chunk(index, steps, gait, oracle, robot)
        return
    if backend == "loky":
        # A loky process pool of our own, kept warm across calls: futures complete without joblib's 10 ms polling
        # of its results, which cost a refinement round (a few tens of ms of work per worker) up to a fifth of its
        # time. Not loky's reusable singleton: joblib's own loky backend shares it and breaks when it is used raw.
        # At most IN_FLIGHT chunks a worker are handed to the pool at a time, refilled as they finish: enough to keep
        # every worker busy while this process writes a chunk, few to drain or cancel when the run stops (a
        # 100 000-step run in chunks of 4 once queued 25 000 at once).
        # Finished futures arrive through a queue their callbacks fill: waiting takes one lock, where
        # concurrent.futures.wait takes every future's in turn (a signal's SystemExit between two of them would
        # leave the others held, and the pool's thread blocked on them).
        executor = _pool(jobs)
        queued = iter(chunks)
        finished: queue.SimpleQueue = queue.SimpleQueue()
        running: set[concurrent.futures.Future] = set()

        def submit(index: int, steps: np.ndarray) -> None:
            future = executor.submit(_evaluate_chunk, index, steps, gait, oracle, robot)
            running.add(future)
            future.add_done_callback(finished.put)

        try:
            for index, steps in itertools.islice(queued, IN_FLIGHT * jobs):
                submit(index, steps)
            while running:
                future = finished.get()
                running.discard(future)
                following = next(queued, None)
                if following is not None:
                    submit(*following)
                yield future.result()
        finally:
            for future in running:
                future.cancel()
        return
    with _backend(backend, scheduler):
        parallel = joblib.Parallel(n_jobs=-1, return_as="generator_unordered", batch_size=1)
        yield from parallel(joblib.delayed(_evaluate_chunk)(i, s, gait, oracle, robot) for i, s in chunks)


class PendingBatch:
    """f of steps handed to the workers and not waited for yet: :meth:`result` waits for every chunk and returns
    the :class:`FeasibilityBatch` in the steps' order; :meth:`cancel` calls off the chunks not started."""

    def __init__(self, futures: list[concurrent.futures.Future] | None = None,
                 done: FeasibilityBatch | None = None) -> None:
        self._futures, self._done = futures or [], done

    def result(self) -> FeasibilityBatch:
        if self._done is None:
            try:
                results = dict(future.result() for future in self._futures)
            except BaseException:
                self.cancel()  # a chunk failed: the others not started are not evaluated for nothing
                raise
            self._done = FeasibilityBatch.concatenate([results[i] for i in range(len(self._futures))])
            self._futures = []
        return self._done

    def cancel(self) -> None:
        for future in self._futures:
            future.cancel()


def submit_parallel(steps: np.ndarray, gait: GaitParams, oracle: OracleParams, *, jobs: int = 1,
                    chunk_size: int = 16, backend: str = "loky", scheduler: str | None = None,
                    robot: str = "talos") -> PendingBatch:
    """Hand f of ``steps`` (n, 4) to ``jobs`` local workers and return at once: the chunks queue behind any handed
    earlier, so workers go from one call's chunks to the next without waiting. With one job or the dask backend,
    f is evaluated here before returning (as :func:`evaluate_parallel`)."""
    if backend != "loky" or jobs == 1:
        return PendingBatch(done=evaluate_parallel(steps, gait, oracle, jobs=jobs, chunk_size=chunk_size,
                                                   backend=backend, scheduler=scheduler, robot=robot))
    executor = _pool(jobs)
    return PendingBatch([executor.submit(_evaluate_chunk, i, chunk, gait, oracle, robot)
                         for i, chunk in _split(steps, chunk_size)])


def _split(steps: np.ndarray, chunk_size: int) -> list[tuple[int, np.ndarray]]:
    """``(index, steps[k: k + chunk_size])`` for consecutive chunks of ``steps``."""
    return [(i, steps[s: s + chunk_size]) for i, s in enumerate(range(0, steps.shape[0], chunk_size))]


def evaluate_parallel(steps: np.ndarray, gait: GaitParams, oracle: OracleParams, *, jobs: int = 1,
                      chunk_size: int = 16, backend: str = "loky", scheduler: str | None = None,
                      robot: str = "talos") -> FeasibilityBatch:
    """f for all ``steps`` (n, 4) of ``robot``, in order, evaluated in parallel chunks."""
    chunks = _split(steps, chunk_size)
    results = dict(evaluate_chunks(chunks, gait, oracle, jobs=jobs, backend=backend, scheduler=scheduler,
                                   robot=robot))
    return FeasibilityBatch.concatenate([results[i] for i in range(len(chunks))])
