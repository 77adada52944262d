"""Stage ``record_walks``: closed-loop LMPC walks (exact reference solver: quadprog), every QP stored in
data/walks/<name>.h5 (layout in pipeline.mpc.walks).

    python -m stages.record_walks [params.yaml]
"""

from __future__ import annotations

from pathlib import Path

from pipeline import params as params_mod
from pipeline.fileio import locks_output
from pipeline.mpc.walks import Push, WalkSpec, record_walk
from pipeline.params import LMPCParams
from pipeline.progress import console
from stages import main

WALKS = Path("data/walks")


def walk_specs(params_path: str | Path | None = None) -> tuple[LMPCParams, list[WalkSpec]]:
    """The LMPC parameters and the walks of params [mpc]."""
    cfg = params_mod.mpc_params(params_path)
    specs = [WalkSpec(w.name, w.plan, None if w.push is None else Push(w.push.time, w.push.velocity), cfg.duration)
             for w in cfg.walks]
    return cfg.lmpc, specs


@locks_output(lambda *args, **kwargs: WALKS)
def run(params_path: str | Path | None = None) -> list[Path]:
    lmpc, specs = walk_specs(params_path)
    paths = []
    with console.status("recording walks"):
        for spec in specs:
            paths.append(record_walk(spec, lmpc, WALKS / f"{spec.name}.h5"))
    return paths


def describe(paths: list[Path]) -> str:
    return f"recorded {len(paths)} walks: " + ", ".join(str(p) for p in paths)


if __name__ == "__main__":
    main(run, describe)
