"""Uniform sampling of the step box into ``data/samples.h5``: deterministic, parallel, resumable, never corrupt.

Determinism: sample ids are 0 .. budget-1; chunk i holds ids [i C, (i+1) C) and draws its steps from
``numpy.random.SeedSequence([seed, i])``, so a sample's step depends only on (seed, id, chunk size, box), not on
the number of workers, the backend, the order chunks finish in, or on interruptions.

Crash safety (a run killed at any moment loses at most the chunks in flight):

* each finished chunk is written to ``<out>.journal/chunk_<i>.h5`` (temporary file, fsync, rename);
* when every chunk of the budget is done, ``<out>`` is rewritten from the journal (and the rows it already had)
  the same way, then the journal is removed. ``<out>`` is therefore always either absent, the previous complete
  file, or the new complete file; never half-written.

Rerunning the same command resumes from the journal. Asking for a larger budget extends the file (same seed:
same first samples); a different seed, box, chunk size, robot or gait/oracle parameters on an existing file is
refused with a message naming what differs.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.fileio import locks_output, set_aside
from pipeline.oracle.feasibility import F_VERSION, STATUS_ERROR, FeasibilityBatch, robot_oracle
from pipeline.oracle.parallel import check_backend, evaluate_chunks
from pipeline.params import TERM_NAMES, GaitParams, OracleParams, SampleParams, as_dict
from pipeline.robot.model import load_robot
from pipeline.sampling.samples_file import (
    ARRAYS,
    CHUNK_SCHEMA,
    batch_rows,
    read_rows,
    read_samples,
    write_rows,
    write_samples,
)


def chunk_steps(seed: int, index: int, chunk_size: int, lower: np.ndarray, upper: np.ndarray, count: int) -> np.ndarray:
    """(count, 4) steps of chunk ``index``: the first ``count`` of its ``chunk_size`` uniform draws, m."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    u = rng.random((chunk_size, lower.size))[:count]
    return lower + (upper - lower) * u


def robot_box(params: SampleParams, robot: str = "talos") -> SampleParams:
    """``params`` with the robot description's step box where it gives none (``lower`` / ``upper`` None)."""
    if params.lower is not None:
        return params
    lower, upper = load_robot(robot).step_box
    return dataclasses.replace(params, lower=lower, upper=upper)


def run_identity(params: SampleParams, gait: GaitParams, oracle: OracleParams, robot: str) -> dict:
    """Everything that determines the sample values, except the budget."""
    return {
        "seed": params.seed,
        "chunk_size": params.chunk_size,
        "lower": list(params.lower),
        "upper": list(params.upper),
        "robot": robot,
        "robot_sha256": load_robot(robot).description_sha256,
        "leg_ik": load_robot(robot).leg_ik,
        "gait": as_dict(gait),
        "oracle": {k: list(v) if isinstance(v, tuple) else v for k, v in as_dict(oracle).items()},
        "terms": list(TERM_NAMES),
        "f_version": F_VERSION,
    }


def with_defaults(identity: dict | None) -> dict | None:
    """A stored samples identity with the fields it predates filled in: f version 1, its robot (Talos: files made
    before other robots), the hash of its robot's description as it is now (files made before robot descriptions, or
    before their hash was recorded), and its leg IK: the closed form where the robot has it, else the numeric IK's
    version 1 (files made before it was recorded)."""
    if identity is None:
        return None
    name = identity.get("robot", "talos")  # files made before other robots: Talos's
    robot = load_robot(name)
    robot_sha256 = identity.get("robot_sha256") or robot.description_sha256
    leg_ik = identity.get("leg_ik") or ("closed-form" if robot.leg_ik == "closed-form" else "numeric-1")
    return {"f_version": 1, **identity, "robot": name, "robot_sha256": robot_sha256, "leg_ik": leg_ik}


def _differences(old: dict, new: dict) -> str:
    keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    parts = []
    for k in keys:
        if isinstance(old.get(k), dict) and isinstance(new.get(k), dict):
            sub = sorted(s for s in set(old[k]) | set(new[k]) if old[k].get(s) != new[k].get(s))
            parts += [f"{k}.{s}: {old[k].get(s)!r} -> {new[k].get(s)!r}" for s in sub]
        else:
            parts.append(f"{k}: {old.get(k)!r} -> {new.get(k)!r}")
    return "; ".join(parts)


@dataclass
class SamplingSummary:
    """What a sampling run did."""

    path: Path
    budget: int
    total: int
    evaluated: int
    resumed_chunks: int
    feasible: int
    errors: int
    seconds: float
    message: str = ""

    @property
    def rate(self) -> float:
        return self.evaluated / self.seconds if self.seconds > 0 else 0.0


class SampleStore:
    """``<out>`` and its journal folder ``<out>.journal``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.journal = self.path.with_name(self.path.name + ".journal")

    def chunk_path(self, index: int) -> Path:
        return self.journal / f"chunk_{index:07d}.h5"

    def existing(self) -> tuple[dict | None, dict[str, np.ndarray] | None]:
        """Identity and arrays of ``<out>`` if it exists (``ValueError`` if it is unreadable or foreign)."""
        if not self.path.exists():
            return None, None
        return read_samples(self.path)

    def journal_identity(self) -> dict | None:
        meta = self.journal / "identity.json"
        if not meta.exists():
            return None
        try:
            return json.loads(meta.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"{meta}: unreadable journal identity ({exc}); remove {self.journal} to restart") from None

    def open_journal(self, identity: dict) -> None:
        self.journal.mkdir(parents=True, exist_ok=True)
        meta = self.journal / "identity.json"
        if not meta.exists():
            tmp = meta.with_suffix(".tmp")
            tmp.write_text(json.dumps(identity, sort_keys=True))
            tmp.replace(meta)

    def journal_chunk(self, index: int, count: int) -> dict[str, np.ndarray] | None:
        """The arrays of journal chunk ``index`` if it is complete with ``count`` rows, else None."""
        rows = read_rows(self.chunk_path(index), CHUNK_SCHEMA, ("id", *ARRAYS))
        return rows if rows is not None and rows["id"].size == count else None

    def write_chunk(self, index: int, arrays: dict[str, np.ndarray]) -> None:
        write_rows(self.chunk_path(index), CHUNK_SCHEMA, arrays)

    def write_samples(self, identity: dict, arrays: dict[str, np.ndarray], budget: int) -> None:
        write_samples(self.path, identity, arrays, budget)


@locks_output(lambda params, *args, **kwargs: params.out)
def run_sampling(
    params: SampleParams,
    gait: GaitParams,
    oracle: OracleParams,
    *,
    robot: str = "talos",
    backend: str = "loky",
    scheduler: str | None = None,
    progress: Callable[[int, int], contextlib.AbstractContextManager[Callable[[FeasibilityBatch], None]]] | None = None,
    replace_stale: bool = False,
) -> SamplingSummary:
    """Bring ``params.out`` to ``params.budget`` samples (resuming, extending or doing nothing), see module doc.

    ``progress(total, already)``, if given, is entered once there is work to do and yields a callback that
    receives each finished chunk in the main process (see :func:`pipeline.progress.sample_progress`).
    Raises ``ValueError`` (data untouched) when the existing file is foreign or was made with other settings; with
    ``replace_stale`` (the DVC stages: DVC caches every output it made) such a file or journal is renamed to
    ``<name>.stale.<k>`` (:func:`pipeline.fileio.set_aside`) and the run starts over.
    """
    start = time.perf_counter()
    check_backend(backend, scheduler)
    params, oracle = robot_box(params, robot), robot_oracle(oracle, robot)  # the robot's box and soles if not given
    store = SampleStore(params.out)
    identity = run_identity(params, gait, oracle, robot)
    old_identity, old = store.existing()
    replaced = []
    for label, other, path in (("the existing file", with_defaults(old_identity), store.path),
                               ("its journal", with_defaults(store.journal_identity()), store.journal)):
        if other is None or other == identity:
            continue
        if not replace_stale:
            raise ValueError(
                f"{store.path}: {label} was made with other settings ({_differences(other, identity)}); "
                f"use --out for a new file or remove the old one"
            )
        replaced.append(f"{path.name} of other settings kept as {set_aside(path).name}")
        if path == store.path:
            old = None
    have = 0 if old is None else old["id"].size
    if have > params.budget and replace_stale:  # DVC: the output must be what the params say, the first `budget`
        kept = set_aside(store.path)
        store.write_samples(identity, {k: v[: params.budget] for k, v in old.items()}, params.budget)
        return SamplingSummary(store.path, params.budget, params.budget, 0, 0,
                               int(np.count_nonzero(old["f"][: params.budget] > 0)),
                               int(np.count_nonzero(old["status"][: params.budget] == STATUS_ERROR)),
                               time.perf_counter() - start,
                               f"the first {params.budget} of the {have} samples, now kept as {kept.name}")
    if have >= params.budget:
        msg = "already complete" if have == params.budget else f"more than the budget of {params.budget}: unchanged"
        return SamplingSummary(store.path, params.budget, have, 0, 0, 0, 0, time.perf_counter() - start, msg)

    c = params.chunk_size
    lower, upper = np.array(params.lower), np.array(params.upper)
    n_chunks = math.ceil(params.budget / c)
    done: dict[int, dict[str, np.ndarray]] = {}
    todo: list[tuple[int, np.ndarray]] = []
    resumed = 0
    for i in range(n_chunks):
        count = min(c, params.budget - i * c)
        if have >= i * c + count:  # fully in the existing file
            done[i] = {k: v[i * c: i * c + count] for k, v in old.items()}
            continue
        arrays = store.journal_chunk(i, count)
        if arrays is not None:
            done[i] = arrays
            resumed += 1
        else:
            todo.append((i, chunk_steps(params.seed, i, c, lower, upper, count)))

    store.open_journal(identity)
    evaluated = 0
    already = sum(v["id"].size for v in done.values())
    with progress(params.budget, already) if progress else contextlib.nullcontext(None) as on_chunk:
        chunks = evaluate_chunks(
            todo, gait, oracle, jobs=params.jobs, backend=backend, scheduler=scheduler, robot=robot
        )
        for index, batch in chunks:
            arrays = batch_rows(batch, np.arange(index * c, index * c + len(batch)))
            store.write_chunk(index, arrays)
            done[index] = arrays
            evaluated += len(batch)
            if on_chunk is not None:
                on_chunk(batch)

    merged = {k: np.concatenate([done[i][k] for i in range(n_chunks)]) for k in ("id", *ARRAYS, "messages")}
    store.write_samples(identity, merged, params.budget)
    shutil.rmtree(store.journal, ignore_errors=True)
    return SamplingSummary(
        path=store.path,
        budget=params.budget,
        total=int(merged["id"].size),
        evaluated=evaluated,
        resumed_chunks=resumed,
        feasible=int(np.count_nonzero(merged["f"] > 0)),
        errors=int(np.count_nonzero(merged["status"] == STATUS_ERROR)),
        seconds=time.perf_counter() - start,
        message="; ".join((["extended"] if have else []) + replaced),
    )
