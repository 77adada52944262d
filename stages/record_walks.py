"""Stage ``record_walks``: closed-loop LMPC walks (exact reference solver: quadprog), every QP stored in
data/walks/<name>.h5 (layout in pipeline.mpc.walks).

    python -m stages.record_walks [params.yaml]
"""

from __future__ import annotations

from pathlib import Path

from pipeline import params as params_mod
from pipeline.mpc.lmpc import LMPCParams
from pipeline.mpc.walks import Push, WalkSpec, record_walk
from pipeline.progress import console
from stages import main

WALKS = Path("data/walks")


def walk_specs(params_path: str | Path = params_mod.DEFAULT_PARAMS_PATH) -> tuple[LMPCParams, list[WalkSpec]]:
    """The LMPC parameters and the walks of params [mpc]."""
    cfg = params_mod.load_yaml(params_path).get("mpc") or {}
    lmpc = params_mod.from_mapping(LMPCParams, cfg.get("lmpc"), "mpc.lmpc")
    duration = float(cfg.get("duration", 10.0))
    specs = []
    for i, w in enumerate(cfg.get("walks") or [{"name": "straight", "plan": "straight"}]):
        if not isinstance(w, dict) or "name" not in w or "plan" not in w:
            raise ValueError(f"params.yaml [mpc].walks[{i}] needs a name and a plan")
        push = w.get("push")
        if push is not None:
            try:
                push = Push(float(push["time"]), (float(push["velocity"][0]), float(push["velocity"][1])))
            except (KeyError, TypeError, IndexError, ValueError):
                raise ValueError(f"params.yaml [mpc].walks[{i}].push needs time (s) and velocity [vx, vy] (m/s)") from None
        specs.append(WalkSpec(str(w["name"]), str(w["plan"]), push, duration))
    return lmpc, specs


def run(params_path: str | Path = params_mod.DEFAULT_PARAMS_PATH) -> list[Path]:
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
