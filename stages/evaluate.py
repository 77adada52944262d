"""Stage ``evaluate``: the exported evaluator against the true f on fresh uniform test steps, beside an RBF SVC
trained on uniform samples at the same budget -> reports/metrics.json (everything), reports/model_summary.json (the
flat numbers of ``dvc metrics show``), reports/learning_curve.json (``dvc plots``), reports/precision_recall.png,
and reports/model.html (the model explorer: the accepted landings of a chosen swing start at both operating
points, the walked samples and the test errors).

The test steps come from the sampling sequence of params [model].test_seed (refused if it equals [sample].seed),
stored in data/test_samples.h5 (resumable like any sampling). The baseline's uniform samples are the first N of
the [sample] sequence (data/baseline_samples.h5 starts as a copy of data/samples.h5 and is extended to N).

    python -m stages.evaluate [params.yaml]
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from pipeline import params as params_mod
from pipeline.fileio import json_safe, sha256_file
from pipeline.model.evaluation import (
    classification_report,
    classifier_fitter,
    curve_rows,
    headline,
    latency,
    leaf_model_fitter,
    learning_curve,
    svc_baseline,
)
from pipeline.model.evaluator import Evaluator
from pipeline.model.metrics import confusion
from pipeline.model.registry import release_card
from pipeline.oracle.feasibility import evaluate as evaluate_f
from pipeline.plots import plot_learning_curve
from pipeline.progress import sample_progress
from pipeline.robot.model import load_robot
from pipeline.sampling.samples_file import read_samples
from pipeline.sampling.tree import default_k_max
from pipeline.sampling.tree_file import read_tree
from pipeline.sampling.uniform import run_sampling
from pipeline.viewer.model_page import explorer_data, write_model_page
from stages import main
from stages.export import model_path
from stages.walking import robot_and_oracle

TEST = Path("data/test_samples.h5")
BASELINE = Path("data/baseline_samples.h5")
METRICS = Path("reports/metrics.json")
HEADLINE = Path("reports/model_summary.json")
CURVE = Path("reports/learning_curve.json")
FIGURE = Path("reports/precision_recall.png")
EXPLORER = Path("reports/model.html")


def _sample(params, gait, oracle, robot: str, label: str, replace_stale: bool):
    return run_sampling(params, gait, oracle, robot=robot,
                        progress=lambda total, already: sample_progress(label, total, already),
                        replace_stale=replace_stale)


def run(params_path: str | Path | None = None, *, robot: str | None = None, replace_stale: bool = False) -> dict:
    """Measure the exported evaluator; ``replace_stale``: test or baseline samples of other settings are set aside
    instead of refused (``dvc repro``)."""
    cfg = params_mod.model_params(params_path)
    sample = params_mod.sample_params(params_path)
    gait = params_mod.gait_params(params_path)
    robot, oracle = robot_and_oracle(params_path, robot)
    if cfg.test_seed == sample.seed:
        raise ValueError(f"[model].test_seed {cfg.test_seed} is the training seed [sample].seed: pick another one")
    evaluator = Evaluator.load(model_path(params_path))
    model_robot = evaluator.header.get("robot", "talos")
    if model_robot != load_robot(robot).name:
        raise ValueError(f"{model_path(params_path)} is a model of {model_robot}, the params walk "
                         f"{load_robot(robot).name}: its test steps would be another robot's")
    tree_path = Path(params_mod.refine_params(params_path).out)
    trained_on = evaluator.header.get("training", {}).get("tree_sha256")
    tree_sha256 = sha256_file(tree_path) if trained_on is not None and tree_path.is_file() else trained_on
    if tree_sha256 != trained_on:
        raise ValueError(f"{model_path(params_path)} was trained on another tree file than {tree_path} (sha256 "
                         f"{str(trained_on)[:12]}... against {tree_sha256[:12]}...): its training samples "
                         "and learning curve would be another model's; run `blink fit` and `blink export` first")
    tree_identity, nodes, train = read_tree(tree_path)
    n_train = int(train["f"].size)

    _sample(replace(sample, budget=cfg.test_budget, seed=cfg.test_seed, out=str(TEST)), gait, oracle, robot,
            "test set", replace_stale)
    _, test = read_samples(TEST)  # the first test_budget steps of the sequence: a larger earlier run holds them too
    test_x, test_f = test["x"][:cfg.test_budget], test["f"][:cfg.test_budget]

    n_base = n_train if cfg.baseline_max is None else min(n_train, cfg.baseline_max)
    if not BASELINE.exists():
        shutil.copyfile(sample.out, BASELINE)
    _sample(
        replace(sample, budget=max(n_base, read_samples(sample.out)[1]["f"].size), out=str(BASELINE)),
        gait,
        oracle,
        robot,
        "baseline samples",
        replace_stale,
    )
    _, uniform = read_samples(BASELINE)
    ux, uy = uniform["x"][:n_base], uniform["f"][:n_base]

    predicted = evaluator.predict(test_x)
    model_report = classification_report(test_f, predicted, evaluator.threshold)
    operating_points = {"default": confusion(test_f, predicted, evaluator.threshold).as_dict(),
                        "conservative": confusion(test_f, predicted, evaluator.conservative_threshold).as_dict()}
    base_report = classification_report(test_f, svc_baseline(ux, uy)(test_x))
    evaluate_f(test_x[:1], gait, oracle, robot)  # model loading and compiled caches, not timed
    t0 = time.perf_counter()
    evaluate_f(test_x[:5], gait, oracle, robot)
    oracle_ms = (time.perf_counter() - t0) / 5 * 1e3
    lat = latency(evaluator, test_x)
    lat["oracle_ms_per_step"] = oracle_ms
    lat["speedup_vs_oracle"] = oracle_ms * 1e3 / lat["single_query_us"]

    # the learning curve refits with the exported model's own setting (chosen on held-out samples by `fit`); a step
    # model's curve refits its classifier, without the gate (which copies it: docs/results.md)
    sizes = sorted({int(round(n_train * (k + 1) / cfg.curve_points)) for k in range(cfg.curve_points)})
    if evaluator.header.get("kind", "leaves") == "steps":
        fit = classifier_fitter(float(evaluator.header["hip_offset"]), **evaluator.header["fit_setting"])
    else:
        fit_setting = evaluator.header.get("fit_setting") or {
            "variant": evaluator.header["variant"], "clip": cfg.clip[0], "min_samples": cfg.min_samples[0],
            "ridge": cfg.ridge}
        k_max = tree_identity["refine"]["k_max"] or default_k_max(train["x"].shape[1])
        fit = leaf_model_fitter(nodes.lower[0], nodes.upper[0], k_max, **fit_setting)
    curve = learning_curve(train["x"], train["f"], fit, ux, uy, test_x, test_f, sizes, evaluator.threshold)
    plot_learning_curve(curve, FIGURE)
    write_model_page(EXPLORER, explorer_data(evaluator, train["x"], train["f"], train["terms"], test_x, test_f,
                                             sole_x=oracle.sole_x, sole_y=oracle.sole_y))
    metrics = {
        "name": evaluator.header.get("name", cfg.name),
        "robot": model_robot,
        "model": model_report,
        "operating_points": operating_points,
        "baseline_svc_uniform": base_report,
        "training_samples": n_train,
        "baseline_samples": n_base,
        "training_uniform_samples": int(np.count_nonzero(train["source"] == 0)),
        "test_samples": int(test_f.size),
        "test_feasible_share": float(np.mean(test_f > 0)),
        "latency": lat,
        "curve": curve,
        "model_file": str(model_path(params_path)),
        "model_checksum": evaluator.checksum,
    }
    METRICS.parent.mkdir(parents=True, exist_ok=True)
    METRICS.write_text(json.dumps(json_safe(metrics), indent=2) + "\n")
    HEADLINE.write_text(json.dumps(json_safe(headline(metrics)), indent=2) + "\n")
    CURVE.write_text(json.dumps(json_safe(curve_rows(curve)), indent=2) + "\n")
    return metrics


def _operating_point(c: dict) -> str:
    """One line for a confusion dict of pipeline.model.metrics (after json_safe: inf and nan are None)."""
    if c["threshold"] is None or not c["tp"] + c["fp"]:
        return "none (no threshold reached the held-out precision target)"
    return (f"f_hat > {c['threshold']:.4g}: precision {c['precision']['value']:.4f} (one-sided 95 % lower bound "
            f"{c['precision_lower']:.4f}), recall {c['recall']['value']:.4f}")


def _release_note(training_samples: int, name: str = "talos_step") -> str:
    """A pointer to the shipped release ``name`` when this run's model (of its robot) learned from fewer steps (the
    quick main job)."""
    try:
        card = release_card(name)
    except ValueError:
        return ""
    samples, model = card["training"]["samples"] or 0, card["metrics"].get("model", {})
    if training_samples >= samples:
        return ""
    return (f"\n  a quick model ({training_samples} training steps): the release model {name} {card['version']} "
            f"({samples} steps, precision {model.get('precision', float('nan')):.4f} npv "
            f"{model.get('npv', float('nan')):.4f} recall {model.get('recall', float('nan')):.4f} on "
            f"{model.get('n')} fresh steps) ships with blink: pipeline.model.release_model('{name}')")


def describe(m: dict) -> str:
    a, b = m["model"], m["baseline_svc_uniform"]
    near_a, near_b = a["near_frontier"], b["near_frontier"]
    return (
        f"test steps {m['test_samples']} ({m['test_feasible_share']:.1%} feasible), training samples "
        f"{m['training_samples']}\n"
        f"  tree model   accuracy {a['accuracy']:.4f} precision {a['precision']:.4f} npv {a['npv']:.4f} recall "
        f"{a['recall']:.4f}"
        f" | near frontier precision {near_a['precision']:.4f}\n"
        f"  SVC uniform  accuracy {b['accuracy']:.4f} precision {b['precision']:.4f} npv {b['npv']:.4f} recall "
        f"{b['recall']:.4f}"
        f" | near frontier precision {near_b['precision']:.4f}\n"
        f"  conservative: {_operating_point(m['operating_points']['conservative'])}\n"
        f"  latency {m['latency']['single_query_us']:.2f} us per query, "
        f"{m['latency']['batch_steps_per_s'] / 1e6:.1f} M steps/s,"
        f" oracle {m['latency']['oracle_ms_per_step']:.1f} ms per step ({m['latency']['speedup_vs_oracle']:.0f}x)"
        + _release_note(m["training_samples"], m.get("name", "talos_step"))
    )


if __name__ == "__main__":
    main(run, describe)
