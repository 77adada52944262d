"""Parallel evaluation of f: rounds handed to the workers and waited for later."""

import numpy as np
import pytest

from pipeline.oracle.feasibility import evaluate
from pipeline.oracle.parallel import PendingBatch, submit_parallel
from pipeline.params import GaitParams, OracleParams


class _Chunk:
    """A chunk's future: its result, or the error it raises; remembers being cancelled."""

    def __init__(self, outcome):
        self.outcome, self.cancelled = outcome, False

    def result(self):
        if isinstance(self.outcome, Exception):
            raise self.outcome
        return self.outcome

    def cancel(self):
        self.cancelled = True
        return True


def test_a_failed_chunk_calls_off_the_others():
    chunks = [_Chunk(RuntimeError("a worker died")), _Chunk((1, None)), _Chunk((2, None))]
    with pytest.raises(RuntimeError, match="a worker died"):
        PendingBatch(chunks).result()
    assert chunks[1].cancelled and chunks[2].cancelled


def test_one_job_evaluates_at_once_and_gives_evaluate_s_f():
    steps = np.array([[0.0, 0.17, 0.2, 0.17], [0.0, 0.17, 0.45, 0.55], [0.1, 0.2, -0.1, 0.3]])
    gait = GaitParams(initial_rest=0.4, final_rest=0.4, single_support=0.6)
    pending = submit_parallel(steps, gait, OracleParams(), jobs=1, chunk_size=2)
    np.testing.assert_array_equal(pending.result().f, evaluate(steps, gait, OracleParams()).f)
    assert pending.result() is pending.result()  # waited for once
