"""Fingerprint of a footstep run's artifacts, to prove that a refactoring changed no behaviour.

    python benchmarks/fingerprint.py RUN_DIR > fp.json

RUN_DIR is a folder where the footstep stages ran (data/, models/, reports/). Prints a JSON of SHA-256 prefixes:
every dataset of the samples, tree, test-sample, leaf-model and f-slice files, the evaluator's predictions on
100 000 fixed uniform steps, and reports/metrics.json without its timings. Two runs are the same when the two JSONs
are equal.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import h5py
import numpy as np

FILES = ("data/samples.h5", "data/tree.h5", "data/test_samples.h5", "data/fit/leaf_models.h5", "data/f_slice.h5")
TIMING_WORDS = ("second", "latency", "_us", "time")


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def dataset_bytes(value) -> bytes:
    """Bytes of a dataset's content (strings joined: object arrays' own bytes are pointers)."""
    if getattr(value, "dtype", None) == object:  # noqa: E721 (numpy dtype equality, not a type comparison)
        return "\x00".join(map(str, value.tolist())).encode()
    return np.ascontiguousarray(value).tobytes()


def without_timings(value):
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if not any(w in k for w in TIMING_WORDS)}
    return value


def fingerprint(root: Path) -> dict[str, str]:
    from pipeline.model.evaluator import Evaluator

    out: dict[str, str] = {}
    for name in FILES:
        if not (root / name).exists():  # data/fit holds the leaf models only with model.kind leaves
            continue
        with h5py.File(root / name, "r") as f:
            f.visititems(lambda key, obj, name=name: out.__setitem__(f"{name}:{key}", digest(dataset_bytes(obj[()])))
                         if isinstance(obj, h5py.Dataset) else None)
    steps = np.random.default_rng(123).uniform([-0.45, -0.05, -0.45, -0.05], [0.45, 0.55, 0.45, 0.55], (100_000, 4))
    out["predictions"] = digest(Evaluator.load(root / "models/talos_step.npz").predict(steps).tobytes())
    metrics = without_timings(json.loads((root / "reports/metrics.json").read_text()))
    out["metrics"] = digest(json.dumps(metrics, sort_keys=True).encode())
    return out


if __name__ == "__main__":
    json.dump(fingerprint(Path(sys.argv[1])), sys.stdout, indent=1, sort_keys=True)
    print()
