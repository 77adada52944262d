"""Versioned model releases: ``models/registry/<name>/<version>/``.

A release holds the evaluator (``<name>.npz``), ``model_card.json`` (robot, step box, params, training data hash,
metrics, latency, code version, date), a short ``README.md`` and ``SHA256SUMS``. It is assembled in a temporary
folder and renamed into place, so a release is complete or absent; an existing version is never overwritten.
``load_release`` verifies every checksum, then the evaluator's own checksum and schema.

Releases shipped with blink live in the same layout under ``pipeline/model/releases/`` (:data:`SHIPPED`):
``release_model("talos_step")`` loads the newest shipped version without running anything.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from pipeline import __version__
from pipeline.fileio import fsync_path, json_safe, locks_output, sha256_file
from pipeline.model.evaluator import Evaluator, EvaluatorFileError

CARD = "model_card.json"
SUMS = "SHA256SUMS"
SHIPPED = Path(__file__).with_name("releases")
"""Root of the releases that ship with the package (``<name>/<version>/`` like a registry)."""


def _git_commit(cwd: Path) -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def step_description(dim: int) -> dict:
    """The header's ``step_fields`` and ``units`` of a model over steps of ``dim`` coordinates (4, or 6 with yaws)."""
    if dim == 6:
        return {"step_fields": ["x_s", "y_s", "theta_s", "x_e", "y_e", "theta_e"],
                "units": "m and rad (yaw about z), in the right (support) sole frame; left sole swings"}
    return {"step_fields": ["x_s", "y_s", "x_e", "y_e"],
            "units": "m, in the right (support) sole frame; left sole swings"}


def _query_text(dim: int) -> str:
    if dim == 6:
        return ("x = (x_s, y_s, theta_s, x_e, y_e, theta_e) in m and rad (left sole start and landing poses in the "
                "right sole\nframe, yaw about z), one step or an (n, 6) batch.")
    return ("x = (x_s, y_s, x_e, y_e) in m (left sole start and landing in the right sole frame), one step or an (n, "
            "4) batch.")


def _readme(card: dict) -> str:
    m = card.get("metrics", {}).get("model", {})
    lat = card.get("metrics", {}).get("latency", {})

    def pct(v):
        return "n/a" if v is None else f"{100 * v:.2f} %"

    cons = card.get("metrics", {}).get("operating_points", {}).get("conservative")
    conservative = "none" if cons is None or cons.get("threshold") is None else (
        f"f_hat > {cons['threshold']:.4g}: precision {pct(cons['precision']['value'])} (one-sided 95 % lower bound "
        f"{pct(cons['precision_lower'])}), recall {pct(cons['recall']['value'])}")
    latency = (f"{lat.get('single_query_us', float('nan')):.2f} us per query, "
               f"{lat.get('batch_steps_per_s', 0) / 1e6:.1f} M steps/s")
    return f"""# {card['name']} {card['version']}

Footstep feasibility model of {card['robot']}: `Evaluator.load("{card['evaluator']}")`, then `feasible(x)` for
{_query_text(len(card['step_box']['lower']))}

* step box: lower {card['step_box']['lower']}, upper {card['step_box']['upper']} (outside: infeasible)
* trained on {card['training']['samples']} walked steps (data sha256 {card['training']['data_sha256'][:16]}...)
* test on {m.get('n', 'n/a')} fresh uniform steps: precision of "feasible" {pct(m.get('precision'))}, NPV
  {pct(m.get('npv'))}, recall {pct(m.get('recall'))}, accuracy {pct(m.get('accuracy'))}
* conservative operating point (`feasible(x, conservative=True)`): {conservative}
* latency: {latency}
* code: blink {card['code']['blink_version']} (commit {card['code']['git_commit']}), {card['date']}

Verify: `sha256sum -c SHA256SUMS`.
"""


@locks_output(lambda evaluator_path, metrics, root, name, version, **kwargs: Path(root) / name / version)
def publish(evaluator_path: str | Path, metrics: dict | None, root: str | Path, name: str, version: str,
            *, params: dict | None = None, dvc_remote: str | None = None) -> Path:
    """Make the release ``root/name/version`` from an evaluator file and its metrics; returns its folder.

    Raises ``ValueError`` if the version exists, the evaluator does not verify, the metrics are not this
    evaluator's (their ``model_checksum``, written by the evaluate stage), or the DVC push fails.
    """
    root = Path(root)
    target = root / name / version
    evaluator = Evaluator.load(evaluator_path)  # verifies schema and checksum before anything is written
    if metrics is not None and metrics.get("model_checksum") != evaluator.checksum:
        found = metrics.get("model_checksum")
        raise ValueError(f"the metrics are not {evaluator_path}'s (they measured "
                         f"{'an unnamed model' if found is None else str(found)[:12] + '...'}, the evaluator is "
                         f"{evaluator.checksum[:12]}...): run `blink evaluate` on it first")
    if target.exists():
        try:
            same = load_release(root, name, version).checksum == evaluator.checksum
        except (EvaluatorFileError, OSError, json.JSONDecodeError, KeyError):
            same = False
        if same:
            return target  # this very evaluator is already released under this version
        raise ValueError(f"{target} already exists with another model: versions are never overwritten; "
                         "publish a new version")
    header = evaluator.header
    card = {
        "name": name,
        "version": version,
        "robot": header.get("robot", "talos"),
        **({"robot_model": header["robot_model"]} if "robot_model" in header else {}),
        "evaluator": f"{name}.npz",
        "evaluator_checksum": evaluator.checksum,
        "schema": {"name": header["schema"], "version": header["schema_version"]},
        "step_box": {"lower": evaluator.lower.tolist(), "upper": evaluator.upper.tolist(),
                     "fields": header.get("step_fields"), "units": header.get("units")},
        "threshold": evaluator.threshold,
        "fit_setting": header.get("fit_setting"),
        "params": params if params is not None else header.get("params"),
        "training": {"data_sha256": header["training"]["tree_sha256"],
                     "samples": (metrics or {}).get("training_samples")},
        "metrics": metrics or {},
        "code": {"blink_version": __version__, "git_commit": _git_commit(Path.cwd())},
        "date": dt.datetime.now(dt.UTC).replace(microsecond=0).isoformat(),
    }
    target.parent.mkdir(parents=True, exist_ok=True)
    staged = re.compile(rf"\.{re.escape(version)}\.[A-Za-z0-9_]+")  # mkdtemp's names for this version only
    for left in target.parent.iterdir():  # staging of a publish of this version killed mid-way: we hold its lock
        if left.is_dir() and staged.fullmatch(left.name):
            shutil.rmtree(left, ignore_errors=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{version}.", dir=target.parent))
    try:
        shutil.copyfile(evaluator_path, staging / card["evaluator"])
        (staging / CARD).write_text(json.dumps(json_safe(card), indent=2) + "\n")
        (staging / "README.md").write_text(_readme(card))
        sums = [f"{sha256_file(staging / f)}  {f}" for f in sorted((card["evaluator"], CARD, "README.md"))]
        (staging / SUMS).write_text("\n".join(sums) + "\n")
        staging.chmod(0o755)
        for file_name in (card["evaluator"], CARD, "README.md", SUMS):  # on disk before the rename shows them
            fsync_path(staging / file_name)
        fsync_path(staging)
        staging.rename(target)
        fsync_path(target.parent)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    if dvc_remote:
        push_to_dvc(target, dvc_remote)
    return target


def dvc_command() -> str | None:
    """The dvc executable: next to the running Python first (a venv not on PATH), then on PATH."""
    here = str(Path(sys.executable).parent)
    return shutil.which("dvc", path=os.pathsep.join([here, os.environ.get("PATH", "")]))


def push_to_dvc(folder: Path, remote: str) -> None:
    """``dvc add`` the release folder and ``dvc push`` it to ``remote`` (a configured DVC remote)."""
    dvc = dvc_command()
    if dvc is None:
        raise ValueError("dvc_remote is set but the dvc command is not installed: pip install 'blink[dvc]'")
    for cmd in ([dvc, "add", str(folder)], [dvc, "push", "-r", remote, f"{folder}.dvc"]):
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        if res.returncode != 0:
            last = (res.stderr or res.stdout).strip().splitlines()
            raise ValueError(f"dvc {cmd[1]} failed: {last[-1] if last else 'no output'}")


def load_release(root: str | Path, name: str, version: str) -> Evaluator:
    """Load a release after checking its SHA256SUMS, its model card and the evaluator's checksum and schema."""
    folder = Path(root) / name / version
    sums = folder / SUMS
    if not sums.is_file():
        raise EvaluatorFileError(f"{folder}: not a release (no {SUMS})")
    for line in sums.read_text().splitlines():
        digest, _, fname = line.partition("  ")
        path = folder / fname
        if not path.is_file():
            raise EvaluatorFileError(f"{folder}: {fname} listed in {SUMS} is missing")
        if sha256_file(path) != digest:
            raise EvaluatorFileError(f"{folder}: {fname} does not match its SHA-256 in {SUMS} (modified or damaged)")
    card = json.loads((folder / CARD).read_text())
    evaluator = Evaluator.load(folder / card["evaluator"])
    if evaluator.checksum != card["evaluator_checksum"]:
        raise EvaluatorFileError(f"{folder}: the evaluator is not the one the model card describes")
    return evaluator


def _version_key(version: str) -> tuple:
    return tuple(int(p) if p.isdigit() else p for p in version.split("."))


def shipped_versions(name: str) -> list[str]:
    """The versions of release ``name`` shipped with blink, oldest first ([] if none)."""
    folder = SHIPPED / name
    found = [p.name for p in folder.iterdir() if (p / SUMS).is_file()] if folder.is_dir() else []
    return sorted(found, key=_version_key)


def release_folder(name: str = "talos_step", version: str | None = None) -> Path:
    """Folder of a shipped release (its evaluator, ``model_card.json`` and ``README.md``); newest if no version."""
    versions = shipped_versions(name)
    if not versions:
        shipped = sorted(p.name for p in SHIPPED.iterdir() if p.is_dir()) if SHIPPED.is_dir() else []
        raise ValueError(f"no shipped release named {name!r} (shipped: {', '.join(shipped) or 'none'})")
    if version is None:
        version = versions[-1]
    elif version not in versions:
        raise ValueError(f"release {name!r} has no shipped version {version!r} (shipped: {', '.join(versions)})")
    return SHIPPED / name / version


def release_card(name: str = "talos_step", version: str | None = None) -> dict:
    """The model card (``model_card.json``) of a shipped release; newest version if none is given."""
    return json.loads((release_folder(name, version) / CARD).read_text())


def release_model(name: str = "talos_step", version: str | None = None) -> Evaluator:
    """The evaluator of a release shipped with blink (newest version by default), verified like any release."""
    folder = release_folder(name, version)
    return load_release(SHIPPED, name, folder.name)
