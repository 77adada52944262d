"""dvc.yaml deps cover the code of every stage: each pipeline/ and stages/ file a stage imports (at import time, in a
fresh interpreter, plus the lazy imports inside functions of those files, read with ast; not those under
``if TYPE_CHECKING:``) is a dep of that stage or inside a dep folder."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib.machinery import EXTENSION_SUFFIXES
from pathlib import Path

import pytest
import yaml

from tests.test_layers import imported_modules

REPO = Path(__file__).resolve().parents[1]
STAGES = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]

PROBE = """
import importlib, json, os, sys
importlib.import_module(sys.argv[1])
root = os.getcwd()
print(json.dumps(sorted(os.path.relpath(m.__file__, root) for m in list(sys.modules.values())
                        if getattr(m, "__file__", None) and os.path.abspath(m.__file__).startswith(root + os.sep))))
"""


def module_file(name: str) -> str | None:
    """The repository file of module ``name`` (or of its parent, for ``from package import name``), if any."""
    for candidate in (name, name.rpartition(".")[0]):
        if not candidate:
            continue
        base = REPO.joinpath(*candidate.split("."))
        for path in (base.with_suffix(".py"), base / "__init__.py"):
            if path.is_file():
                return str(path.relative_to(REPO))
    return None


def source_of(rel: str) -> str:
    """The repository file a module was built from: itself, or for a compiled extension (pipeline/mpc/_entry.*.so,
    setup.py) its C source, which must exist."""
    if not rel.endswith(tuple(EXTENSION_SUFFIXES)):
        return rel
    source = Path(rel).name.split(".")[0] + ".c"
    assert (REPO / Path(rel).parent / source).is_file(), f"no C source beside the extension {rel}"
    return str(Path(rel).parent / source)


def with_lazy_imports(files: set[str]) -> set[str]:
    """``files`` and, transitively, the repository modules their import statements name (function bodies too)."""
    files = {source_of(f) for f in files}
    todo, seen = list(files), set(files)
    while todo:
        rel = todo.pop()
        if rel.endswith(".c"):  # a compiled extension's source: it imports no Python module
            continue
        parts = list(Path(rel).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        module = ".".join(parts[:-1] if is_package else parts)
        for name in imported_modules(module, (REPO / rel).read_text(), is_package, runtime_only=True):
            found = module_file(name)
            if found and found.split("/")[0] in ("pipeline", "stages") and found not in seen:
                seen.add(found)
                todo.append(found)
    return seen


def covered(path: str, deps: list[str]) -> bool:
    return any(path == d or path.startswith(d.rstrip("/") + "/") for d in deps)


def dep_paths(stage: dict) -> list[str]:
    return [d if isinstance(d, str) else next(iter(d)) for d in stage.get("deps", [])]


def test_checker_itself():
    assert covered("pipeline/mpc/pldp.py", ["pipeline/mpc"]) and covered("pipeline/mpc/pldp.py", ["pipeline"])
    assert not covered("pipeline/mpc_extra.py", ["pipeline/mpc"]) and not covered("pipeline/params.py", ["stages"])
    lazy = with_lazy_imports({"stages/sample.py"})  # imports pipeline.robot.model inside run()
    assert "pipeline/robot/model.py" in lazy and "pipeline/sampling/uniform.py" in lazy
    assert source_of(f"pipeline/mpc/_entry{EXTENSION_SUFFIXES[0]}") == "pipeline/mpc/_entry.c"


@pytest.mark.parametrize("name", sorted(STAGES))
def test_stage_deps_cover_its_code(name):
    stage = STAGES[name]
    cmd = stage["cmd"].split()
    assert cmd[:3] == ["python", "-m", cmd[2]] and cmd[2].startswith("stages."), stage["cmd"]
    res = subprocess.run([sys.executable, "-c", PROBE, cmd[2]], cwd=REPO, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    assert res.returncode == 0, res.stderr
    files = with_lazy_imports({f for f in json.loads(res.stdout) if f.split(os.sep)[0] in ("pipeline", "stages")})
    assert f"stages/{cmd[2].split('.')[1]}.py" in files
    missing = sorted(f for f in files if not covered(f, dep_paths(stage)))
    assert missing == [], f"dvc.yaml stage {name}: add deps covering {missing}"


@pytest.mark.parametrize("stage", ["fit"])
def test_every_model_setting_the_stage_reads_is_a_dvc_param(stage):
    """A ``cfg.<name>`` the stage's module reads from the model section is in its dvc.yaml ``params``, so that
    ``dvc repro`` reruns the stage when it changes."""
    import re

    source = (REPO / "stages" / f"{stage}.py").read_text()
    read = set(re.findall(r"\bcfg\.([a-z_]+)\b", source))
    listed = {p.split(".", 1)[1] for p in STAGES[stage].get("params", []) if p.startswith("model.")}
    assert "max_depth" in read and read - listed == set()
