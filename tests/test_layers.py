"""The layer rule of the library (docs/architecture.md), read from the source with ``ast``.

Low to high: the shared modules (and the package root) < robot < gait < oracle < sampling < model. A module may
import its own layer and the layers below. ``mpc`` stands apart: it imports only the shared modules. Only
``pipeline.cli`` may import ``stages``, and nothing imports ``pipeline.cli``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# "": pipeline/__init__.py
SHARED = ("", "validation", "angles", "fileio", "params", "storage", "progress", "plots", "timing", "signals")
RANK = {**dict.fromkeys(SHARED, 0), "robot": 1, "gait": 2, "oracle": 3, "sampling": 4, "model": 5, "planner": 6,
        "viewer": 6}
PARTS = set(RANK) | {"mpc", "cli"}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(module: str, source: str, is_package: bool = False, runtime_only: bool = False) -> list[str]:
    """Every module an import statement of ``source`` names (anywhere in the file, lazy imports included;
    ``runtime_only``: not those under ``if TYPE_CHECKING:``); ``from a import b`` counts as ``a.b`` (b may be a
    module)."""
    package = module if is_package else module.rpartition(".")[0]
    tree = ast.parse(source)
    skipped = set()
    if runtime_only:
        for node in ast.walk(tree):
            test = getattr(node, "test", None)
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(test):
                skipped |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    out = []
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            out += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            out += [f"{base}.{alias.name}" for alias in node.names]
    return out


def part(module: str) -> str | None:
    """The part of the library a module belongs to ("" for the package root), None outside ``pipeline``."""
    names = module.split(".")
    if names[0] != "pipeline":
        return "stages" if names[0] == "stages" else None
    if len(names) == 1 or names[1].startswith("__"):  # pipeline, pipeline.__version__
        return ""
    return names[1]


def violation(importer: str, imported: str) -> str | None:
    """Why ``importer`` may not import ``imported``, or None if it may."""
    src, dst = part(importer), part(imported)
    if dst is None or src == dst:
        return None
    if dst == "cli":
        return "nothing imports pipeline.cli"
    if dst == "stages":
        return None if src == "cli" else "only pipeline.cli imports stages"
    if src in ("cli", "stages"):
        return None
    if src not in PARTS or dst not in PARTS:
        return f"unknown part of the library: {src if src not in PARTS else dst!r} (add it to tests/test_layers.py)"
    if src == "mpc" or dst == "mpc":
        if (src == "mpc" and RANK.get(dst) == 0) or (src == "planner" and dst == "mpc"):
            return None  # the planner walks its plans with the walking MPC
        return "mpc imports only the shared modules and is imported only by the planner"
    if RANK[dst] > RANK[src]:
        return f"{src or 'pipeline'} (layer {RANK[src]}) imports the higher layer {dst} ({RANK[dst]})"
    return None


def violations(module: str, source: str, is_package: bool = False) -> list[str]:
    return [f"{module} imports {name}: {why}" for name in imported_modules(module, source, is_package)
            if (why := violation(module, name)) is not None]


def source_files() -> list[Path]:
    return sorted((REPO / "pipeline").rglob("*.py")) + sorted((REPO / "stages").rglob("*.py"))


def test_every_module_of_the_library_is_in_a_known_part():
    unknown = {module_name(p) for p in source_files() if part(module_name(p)) not in PARTS | {"stages"}}
    assert not unknown


def test_no_module_imports_a_higher_layer():
    found = []
    for path in source_files():
        found += violations(module_name(path), path.read_text(), path.name == "__init__.py")
    assert found == []


@pytest.mark.parametrize(
    "module, source, bad",
    [
        ("pipeline.robot.model", "from pipeline.model.evaluator import Evaluator", True),
        ("pipeline.gait.walk", "def f():\n    from pipeline.oracle import collision\n", True),
        ("pipeline.sampling.tree", "import pipeline.cli", True),
        ("pipeline.model.registry", "from stages import fit", True),
        ("stages.gait_demo", "from pipeline.cli import format_gait_summary", True),
        ("pipeline.mpc.pldp", "from pipeline.robot import model", True),
        ("pipeline.planner.walk", "from pipeline.mpc.walks import run_walk", False),
        ("pipeline.model.evaluator", "from pipeline.mpc import pldp", True),
        ("pipeline.mpc.lmpc", "from pipeline.planner import plan", True),
        ("pipeline.model.evaluation", "from pipeline.mpc.walks import read_walk", True),
        ("pipeline.storage", "from pipeline.gait.walk import StepTrajectory", True),
        ("pipeline.gui", "import numpy", False),
        ("pipeline.gui", "from pipeline import params", True),
        ("pipeline.gait.trajectory_file", "from .walk import StepTrajectory\nfrom ..oracle import feasibility", True),
        ("pipeline.gait.trajectory_file", "from .walk import StepTrajectory\nfrom ..robot import model", False),
        ("pipeline.mpc.lmpc", "from pipeline import params, validation, __version__", False),
        (
            "pipeline.model.evaluation",
            "from pipeline.sampling.tree import BoxTree\nfrom pipeline.fileio import json_safe",
            False,
        ),
        ("pipeline.cli", "from stages import fit\nfrom pipeline.mpc import bench", False),
        ("stages.fit", "from pipeline.model.leaf_file import read_leaf_models\nfrom stages import main", False),
    ],
)
def test_the_checker_itself(module, source, bad):
    assert bool(violations(module, source)) is bad
