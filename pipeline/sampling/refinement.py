"""``blink refine``: grow the box tree from data/samples.h5 with the real oracle, resumable like sampling.

The tree's choices are a pure function of (initial samples, refine params, seed), and ``pipeline.sampling.tree.refine``
consumes its random stream in a fixed order, so a run can be replayed: every finished round (its points and the
full oracle output) is committed to ``<out>.journal/round_<r>.npz`` (temporary file, fsync, rename). A restarted
run replays the tree from the start, takes the values of the rounds already in the journal (checking that the
points are bit-identical) and evaluates only the rest. At the end ``<out>`` (tree + every sample) is written
atomically and the journal removed. Killed at any moment, rerun, it ends with the file an uninterrupted run gives.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline import validation
from pipeline.fileio import locks_output, set_aside
from pipeline.oracle.feasibility import F_VERSION, STATUS_ERROR, robot_oracle
from pipeline.oracle.parallel import PendingBatch, check_backend, submit_parallel
from pipeline.params import MAX_JOBS, RULE_SETTINGS, GaitParams, OracleParams, RefineParams, as_dict
from pipeline.robot.model import load_robot
from pipeline.sampling.active import active_refine
from pipeline.sampling.samples_file import ARRAYS, batch_rows, identity_hash, read_round, read_samples, write_round
from pipeline.sampling.straddle import straddle_refine
from pipeline.sampling.tree import BoxTree, refine
from pipeline.sampling.tree_file import ROUND_SCHEMA, SOURCE_TREE, SOURCE_UNIFORM, read_tree, write_tree
from pipeline.sampling.uniform import with_defaults


@dataclass
class RefineSummary:
    path: Path
    initial: int
    total: int
    evaluated: int
    resumed_rounds: int
    leaves: int
    frontier: int
    feasible: int
    errors: int
    seconds: float
    message: str = ""

    @property
    def rate(self) -> float:
        return self.evaluated / self.seconds if self.seconds > 0 else 0.0


def _rule_settings(settings: dict) -> dict:
    """The refine settings that make a run's tree: without the settings of the rules it does not use
    (:data:`pipeline.params.RULE_SETTINGS`), so that changing one of those (``lookahead`` for a straddle run) does
    not make a finished run "other settings"."""
    others = {k for rule, keys in RULE_SETTINGS.items() if rule != settings.get("rule") for k in keys}
    own = set(RULE_SETTINGS.get(settings.get("rule"), ()))
    return {k: v for k, v in settings.items() if k in own or k not in others}


def _with_defaults(identity: dict) -> dict:
    """A stored run identity with the settings it predates filled in at their defaults (files made before ``rule``
    existed were made with the 2010 tree, the default; before ``f_version``, by f version 1) and without the
    settings its rule does not read (:func:`_rule_settings`), so that such a finished run is still recognised."""
    refine_defaults = {k: v for k, v in as_dict(RefineParams()).items() if k not in ("out", "samples")}
    if not isinstance(identity.get("refine"), dict):
        return identity
    return {"f_version": 1, **identity, "refine": _rule_settings({**refine_defaults, **identity["refine"]})}


class _Pending:
    """A round's values still being evaluated: ``result()`` waits for them (and journals the round), ``cancel()``
    calls off its chunks not started."""

    def __init__(self, result: Callable[[], np.ndarray], cancel: Callable[[], None]) -> None:
        self.result, self.cancel = result, cancel


@locks_output(lambda params, *args, **kwargs: params.out)
def run_refinement(
    params: RefineParams,
    gait: GaitParams,
    oracle: OracleParams,
    *,
    jobs: int = 1,
    robot: str = "talos",
    backend: str = "loky",
    scheduler: str | None = None,
    progress: Callable[[int, int], contextlib.AbstractContextManager[Callable]] | None = None,
    replace_stale: bool = False,
) -> RefineSummary:
    """Grow the tree of ``params.samples`` by ``params.budget`` oracle evaluations into ``params.out``.

    ``progress(total, already)`` yields a callback ``update(tree, n_new)`` called after every round.
    Raises ``ValueError`` (data untouched) on a foreign samples file or settings that differ from an existing
    tree file or journal; with ``replace_stale`` (the DVC stages) those are renamed to ``<name>.stale.<k>`` and
    the run starts over.
    """
    start = time.perf_counter()
    jobs = validation.positive_int("jobs", jobs, MAX_JOBS)
    check_backend(backend, scheduler)
    sample_identity, initial = read_samples(params.samples)
    oracle = robot_oracle(oracle, robot)  # the robot's sole patch if the params give none
    stored, model = with_defaults(sample_identity), load_robot(robot)
    if sample_identity["gait"] != as_dict(gait) or stored["robot"] != robot:
        raise ValueError(f"{params.samples} was made with other gait parameters or robot than this run's")
    if stored["leg_ik"] != model.leg_ik:
        raise ValueError(f"{params.samples} was walked by leg IK {stored['leg_ik']}, this blink walks {robot} with "
                         f"{model.leg_ik}: its f and this run's would mean different things in one tree")
    if stored["robot_sha256"] != model.description_sha256:
        raise ValueError(f"{params.samples} was made with another description (or URDF) of {robot} than today's: its "
                         "f and this run's would mean different things in one tree")
    oracle_now = {k: list(v) if isinstance(v, tuple) else v for k, v in as_dict(oracle).items()}
    sample_f_version = sample_identity.get("f_version", 1)  # files that predate the field: version 1
    if sample_f_version != F_VERSION:
        raise ValueError(f"{params.samples} was made by version {sample_f_version} of f, this blink "
                         f"computes version {F_VERSION}: its f and this run's would mean different things")
    if sample_identity.get("oracle", oracle_now) != oracle_now:
        stored = sample_identity["oracle"]
        changed = sorted(k for k in set(stored) | set(oracle_now) if stored.get(k) != oracle_now.get(k))
        raise ValueError(f"{params.samples} was made with other [oracle] settings ({', '.join(changed)}): its f and "
                         "this run's would mean different things in one tree")
    identity = {
        "samples_sha256": identity_hash(sample_identity),
        "initial": int(initial["id"].size),
        "refine": _rule_settings({k: v for k, v in as_dict(params).items() if k not in ("out", "samples")}),
        "oracle": oracle_now,
        "f_version": F_VERSION,
    }
    out = Path(params.out)
    journal = out.with_name(out.name + ".journal")
    replaced = []
    if out.exists():
        old, nodes, samples = read_tree(out)
        if _with_defaults(old) == identity:
            return RefineSummary(out, identity["initial"], int(samples["id"].size), 0, 0,
                                 int(nodes.leaves.size), -1,
                                 int(np.count_nonzero(samples["f"] > 0)),
                                 int(np.count_nonzero(samples["status"] == STATUS_ERROR)),
                                 time.perf_counter() - start, "already complete")
        if not replace_stale:
            raise ValueError(f"{out} exists and was made with other settings or samples; use --out or remove it")
        replaced.append(f"{out.name} of other settings kept as {set_aside(out).name}")
    meta = journal / "identity.json"
    if meta.exists() and _with_defaults(json.loads(meta.read_text())) != identity:
        if not replace_stale:
            raise ValueError(f"{journal} belongs to a run with other settings; remove it to start over")
        replaced.append(f"{journal.name} of other settings kept as {set_aside(journal).name}")
    journal.mkdir(parents=True, exist_ok=True)
    if not meta.exists():
        tmp = meta.with_suffix(".tmp")
        tmp.write_text(json.dumps(identity, sort_keys=True))
        tmp.replace(meta)

    lower, upper = np.array(sample_identity["lower"]), np.array(sample_identity["upper"])
    rounds: list[dict[str, np.ndarray]] = []
    state = {"resumed": 0, "evaluated": 0}
    # A round's journal file is written by a thread while the tree picks and the workers evaluate the next round;
    # at most one write is pending, so a crash loses at most that round and the one in flight (with lookahead, also
    # the one queued behind it).
    writer = concurrent.futures.ThreadPoolExecutor(max_workers=1)
    pending: list[concurrent.futures.Future] = []

    def oracle_f(points: np.ndarray):
        """f of a round: from the journal if it holds the round, else handed to the workers (pending values, waited
        for when the tree asks for them)."""
        r = len(rounds)
        rounds.append({})
        path = journal / f"round_{r:07d}.npz"
        rows = read_round(path, ROUND_SCHEMA)
        if rows is not None and rows["x"].shape == points.shape and np.array_equal(rows["x"], points):
            state["resumed"] += 1
            rounds[r] = rows
            return rows["f"]
        batch = submit_parallel(points, gait, oracle, jobs=jobs, chunk_size=max(1, -(-points.shape[0] // jobs)),
                                backend=backend, scheduler=scheduler, robot=robot)
        return _Pending(lambda: commit(r, path, batch), batch.cancel)

    def commit(r: int, path: Path, batch: PendingBatch) -> np.ndarray:
        rows = rounds[r] = batch_rows(batch.result())
        while pending:
            pending.pop().result()  # a failed write (disk full...) stops the run here
        pending.append(writer.submit(write_round, path, ROUND_SCHEMA, rows))
        state["evaluated"] += rows["f"].size
        return rows["f"]

    with progress(params.budget, 0) if progress else contextlib.nullcontext(None) as update:
        def on_round(tree: BoxTree, index: int, points: np.ndarray, values: np.ndarray) -> None:
            if update is not None:
                update(tree, points.shape[0])

        try:
            common = dict(k_max=params.k_max, seed=params.seed, initial=(initial["x"], initial["f"]),
                          on_round=on_round)
            if params.rule == "active":
                tree = active_refine(oracle_f, lower, upper, params.budget, pool=params.active_pool,
                                     growth=params.active_growth, min_batch=params.active_min_batch, **common)
            elif params.rule == "straddle":
                tree = straddle_refine(oracle_f, lower, upper, params.budget, batch=params.batch,
                                       candidates=params.straddle_candidates, neighbours=params.straddle_neighbours,
                                       clip=params.straddle_clip, **common)
            else:
                tree = refine(oracle_f, lower, upper, params.budget, batch=params.batch, rho_boost=params.rho_boost,
                              candidates=params.candidates, fps_margin=params.fps_margin,
                              lookahead=params.lookahead, **common)
            while pending:
                pending.pop().result()
        finally:
            writer.shutdown(wait=True)

    n0 = initial["id"].size
    new = {k: np.concatenate([r[k] for r in rounds]) for k in (*ARRAYS, "messages")}
    samples = {k: np.concatenate([initial[k], new[k]]) for k in (*ARRAYS, "messages")}
    samples["id"] = np.arange(samples["f"].size, dtype=np.int64)
    samples["source"] = np.r_[np.full(n0, SOURCE_UNIFORM), np.full(new["f"].size, SOURCE_TREE)].astype(np.int8)
    samples["round"] = np.r_[
        np.full(n0, -1), np.concatenate([np.full(r["f"].size, i) for i, r in enumerate(rounds)])
    ].astype(np.int32)
    np.testing.assert_array_equal(samples["x"], tree.X)  # the tree holds exactly these samples, in this order
    write_tree(out, identity, sample_identity, lower, upper, tree.k_max, tree.node_arrays(), samples)
    shutil.rmtree(journal, ignore_errors=True)
    return RefineSummary(
        path=out,
        initial=int(n0),
        total=int(samples["id"].size),
        evaluated=state["evaluated"],
        resumed_rounds=state["resumed"],
        leaves=len(tree.leaves()),
        frontier=len(tree.frontier_leaves()),
        feasible=int(np.count_nonzero(samples["f"] > 0)),
        errors=int(np.count_nonzero(samples["status"] == STATUS_ERROR)),
        seconds=time.perf_counter() - start,
        message="; ".join(replaced),
    )
