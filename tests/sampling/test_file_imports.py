"""Reading samples and trees (and fitting leaf models from a tree) needs no robot code."""

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_file_formats_and_fit_stage_import_no_robot_code():
    code = ("import sys\n"
            "import pipeline.sampling.samples_file, pipeline.sampling.tree_file, stages.fit\n"
            "print(','.join(sorted({m.split('.')[0] for m in sys.modules}\n"
            "                      & {'pinocchio', 'coal', 'example_robot_data', 'joblib'})))\n")
    res = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == ""
