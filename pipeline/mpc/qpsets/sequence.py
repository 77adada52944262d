"""A sequence of QPs in qpsolvers' form, and the exact solution the generators steer their closed loop with."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

FIELDS = ("P", "q", "G", "h", "A", "b", "lb", "ub")
"""The arrays of a sequence, qpsolvers' names; each is (K, ...) or None when the sequence has none."""


@dataclass(frozen=True, eq=False)
class QPSequence:
    """K QPs  min 1/2 x^T P_k x + q_k^T x  s.t.  G_k x <= h_k,  A_k x = b_k,  lb_k <= x <= ub_k  (x (n,)).

    ``P`` (K, n, n), ``q`` (K, n); ``G`` (K, m, n), ``h`` (K, m); ``A`` (K, p, n), ``b`` (K, p); ``lb``, ``ub``
    (K, n) (+-inf where a variable is free); absent constraint kinds are None. ``name`` and ``formulation`` (the
    paper and the parameters the generator used, JSON-serialisable) say what the QPs are.
    """

    name: str
    P: np.ndarray
    q: np.ndarray
    G: np.ndarray | None = None
    h: np.ndarray | None = None
    A: np.ndarray | None = None
    b: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None
    formulation: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        K, n = self.q.shape
        if self.P.shape != (K, n, n):
            raise ValueError(f"QPSequence {self.name!r}: P must be (K, n, n) = ({K}, {n}, {n}), got {self.P.shape}")
        for mat, vec in (("G", "h"), ("A", "b")):
            M, v = getattr(self, mat), getattr(self, vec)
            if (M is None) != (v is None):
                raise ValueError(f"QPSequence {self.name!r}: {mat} and {vec} go together")
            if M is not None and (M.ndim != 3 or M.shape[0] != K or M.shape[2] != n or v.shape != M.shape[:2]):
                raise ValueError(f"QPSequence {self.name!r}: {mat} must be (K, m, {n}) and {vec} (K, m), got "
                                 f"{M.shape} and {v.shape}")
        for key in ("lb", "ub"):
            v = getattr(self, key)
            if v is not None and v.shape != (K, n):
                raise ValueError(f"QPSequence {self.name!r}: {key} must be ({K}, {n}), got {v.shape}")
        json.dumps(self.formulation)  # a TypeError here names a field the file could not hold

    def __len__(self) -> int:
        return self.q.shape[0]

    @property
    def n(self) -> int:
        """Number of variables."""
        return self.q.shape[1]

    def arrays(self, k: int) -> dict[str, np.ndarray | None]:
        """QP k as a dict of qpsolvers' argument names (P, q, G, h, A, b, lb, ub) to arrays or None."""
        return {key: (None if getattr(self, key) is None else getattr(self, key)[k]) for key in FIELDS}

    def problem(self, k: int):
        """QP k as a ``qpsolvers.Problem``."""
        from qpsolvers import Problem

        return Problem(**self.arrays(k))


def exact_solution(arrays: dict[str, np.ndarray | None]) -> np.ndarray:
    """The solution of one QP (qpsolvers' argument names) by quadprog through qpsolvers: what the generators
    apply to close their loop (an independent solver, not the one under test). ``ValueError`` if infeasible."""
    from qpsolvers import Problem, solve_problem

    solution = solve_problem(Problem(**arrays), solver="quadprog")
    if not solution.found:
        raise ValueError("the generator's QP has no solution (quadprog)")
    return np.asarray(solution.x)


def stack(name: str, qps: list[dict[str, np.ndarray | None]], formulation: dict) -> QPSequence:
    """One :class:`QPSequence` from a list of QPs given as qpsolvers' argument dicts (same kinds in each)."""
    arrays = {key: (None if qps[0][key] is None else np.stack([qp[key] for qp in qps]).astype(np.float64))
              for key in FIELDS}
    return QPSequence(name=name, formulation=formulation, **arrays)
