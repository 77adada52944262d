"""Score evaluator files on test sample files: both operating points, with Wilson 95 % intervals.

    python benchmarks/score_models.py MODEL.npz@TEST.h5 [MODEL.npz@TEST.h5 ...]

For each pair: precision, NPV and recall of "feasible" at the model's threshold and at its conservative threshold,
the one-sided 95 % Clopper-Pearson lower bound of precision, the accepted steps with f < -0.1 (gross) and the worst
accepted f. The test file holds steps with their true f (``blink sample --out``, or an evaluate stage's
``data/test_samples.h5``); nothing is fitted or chosen here.
"""

from __future__ import annotations

import argparse

from pipeline.model.evaluator import Evaluator
from pipeline.model.metrics import Rate, confusion
from pipeline.sampling.samples_file import read_samples


def _rate(r: Rate) -> str:
    return f"{100 * r.value:.2f} % [{100 * r.low:.2f}, {100 * r.high:.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pairs", nargs="+", help="MODEL.npz@TEST.h5")
    args = parser.parse_args()
    for pair in args.pairs:
        model_path, sep, test_path = pair.partition("@")
        if not sep:
            parser.error(f"expected MODEL.npz@TEST.h5, got {pair!r}")
        model = Evaluator.load(model_path)
        _, samples = read_samples(test_path)
        predicted = model.predict(samples["x"])
        print(f"{model_path} on {test_path}: {samples['f'].size} steps, {100 * (samples['f'] > 0).mean():.1f} % "
              "feasible")
        for name, threshold in (("default", model.threshold), ("conservative", model.conservative_threshold)):
            c = confusion(samples["f"], predicted, threshold)
            print(f"  {name:12s} f_hat > {threshold:.4g}: precision {_rate(c.precision)} (one-sided lower bound "
                  f"{100 * c.precision_lower:.2f} %), NPV {_rate(c.npv)}, recall {_rate(c.recall)}, "
                  f"{c.fp} false accepts ({c.gross_false_accepts} gross, worst f {c.worst_accepted_f:.4f}), "
                  f"{c.fn} false rejects")


if __name__ == "__main__":
    main()
