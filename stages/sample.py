"""Stage ``sample``: uniform samples of the step box with the real oracle, into data/samples.h5 (resumable).

    python -m stages.sample [params.yaml]
"""

from __future__ import annotations

from pathlib import Path

from pipeline import params as params_mod
from pipeline.progress import sample_progress
from pipeline.sampling.uniform import SamplingSummary, run_sampling
from stages import main
from stages.walking import robot_and_oracle


def run(params_path: str | Path | None = None, *, backend: str = "loky", scheduler: str | None = None,
        robot: str | None = None, replace_stale: bool = False, **overrides) -> SamplingSummary:
    """Read params [robot] [sample] [gait] [oracle] (``overrides`` replace [sample] entries, ``robot`` [robot].name),
    sample, return the summary. ``replace_stale``: a file or journal of other settings is set aside instead of
    refused (``dvc repro``)."""
    sample = params_mod.sample_params(params_path, **overrides)
    gait = params_mod.gait_params(params_path)
    robot, oracle = robot_and_oracle(params_path, robot)  # an unknown robot: refused before anything is written
    return run_sampling(sample, gait, oracle, robot=robot, backend=backend, scheduler=scheduler,
                        progress=lambda total, already: sample_progress("sampling f", total, already),
                        replace_stale=replace_stale)


def describe(s: SamplingSummary) -> str:
    """One-paragraph summary of a sampling run."""
    if s.evaluated == 0:
        return f"{s.path}: {s.total} samples, {s.message}"
    return (
        f"{s.path}: {s.total} samples ({s.evaluated} evaluated now, {s.resumed_chunks} chunks resumed"
        f"{', ' + s.message if s.message else ''}); feasible {s.feasible} ({s.feasible / s.total:.1%}), "
        f"evaluation errors {s.errors}; {s.seconds:.1f} s, {s.rate:.1f} samples/s"
    )


if __name__ == "__main__":
    main(run, describe)
