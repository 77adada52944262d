"""PLDP for any dense strictly convex QP, and for sequences of QPs that share their matrices.

    minimise 1/2 u^T Q u + p^T u   subject to   lb <= A u <= ub        (u (n,), A (m, n))

:class:`DenseSolver` holds what depends on (Q, A) only, computed once: the Cholesky factor Q = L L^T, L^{-1},
C = A L^{-T} (the least-distance form of :mod:`pipeline.mpc.pldp`: min 1/2 |v - v0|^2, lb <= C v <= ub with
v = L^T u, v0 = -L^{-1} p), and the pairing of parallel rows: rows of A that are multiples of one another
(``G u <= h`` written as ``[P; -P] u <= [h1; h2]``, as controllers write ZMP or input bounds) become one
double-sided row whose interval is the intersection of theirs. A sequence of MPC QPs changes only p and the
bounds, so each call costs the active-set iterations and a few n^2 products. Equality rows (lb = ub) are always in
the working set and never leave it; simple bounds are rows of the identity.

An exact solve without an iteration limit first runs the dual start of :mod:`pipeline.mpc.dual` (Goldfarb-Idnani
on the same least-distance form, from v0 or from v0 and a previous Solution's active set, Gram entries from
K = C C^T kept per solver); its optimum is checked (the least-distance KKT conditions: every row within 1e-9 of
its interval in distance, multipliers >= 0, stationarity) and taken. Otherwise (an iteration limit, the paper's
mode, a point given as warm start, or a dual optimum that fails its check) the primal start below runs.

The primal start, with no linear program: the unconstrained optimum v0, or the point u given as a warm start, projected
onto the equalities of the rows it carries: the equality rows and, for a warm start from a previous
:class:`Solution`, its active set (so v0 projected onto the guessed active set: the solution itself when the
guess is right. From the previous u instead, an MPC's unshifted jerks, the LIPM walks below take 5-10x more
iterations than cold; from its active set, 2-3x fewer). Rows the start still violates are relaxed by one
elastic variable sigma >= 0 (row i becomes c_i v - s_i sigma within its bounds, s_i a little more than its
violation, so (v, sigma = 1) is feasible) whose objective is rho sigma, in units where |v0|, |v| <= 1 (so that
nothing depends on the scale of p and the bounds). The same active-set kernel drives sigma down and stops the
moment sigma reaches 0: that point is feasible, and the kernel then runs on the QP itself from it, so the result
and its multipliers never depend on rho. If the kernel instead converges with sigma > 0, its multipliers / rho
are checked as a Farkas certificate (sum y_i a_i = 0 and sum y_i b_i < 0 in the rows' <= form, to 1e-9 of their
scales): the rows with positive y are the constraints that cannot hold together (:class:`InfeasibleQPError`).
Otherwise rho grows by 10^4 (at most 4 rounds). Should the phase end with neither a feasible point nor a proof, a
linear program referees (off the hot path: no QP of the test sequences, nor 1 500 random ones feasible or not at
scales 1e-3 to 1e6, needs it) and the solve restarts from its point. ``max_iter`` limits the second run only: the
point it returns is feasible. Parallel rows whose bounds meet at one value (an equality written as two
inequalities) become an equality; its multiplier goes back to whichever row's bound it holds.

:func:`solve_qp` keeps the last few solvers by the bytes of (Q, A), so a loop over a QP sequence that calls it
pays the factorisation once (the most recent solver's matrices are compared with the call's inside the compiled
call, bit for bit); :func:`solve_problem` takes and returns qpsolvers' ``Problem`` and ``Solution``.

A call hands its arrays to the compiled kernel as they are when they are C-contiguous float64 (int64 for a
warm start's rows), from C (:mod:`pipeline.mpc._entry`, which also takes read-only ones) or, without it or for a
call it does not take, through numba's dispatcher; anything else (lists, other dtypes, strided arrays, and
read-only ones on numba's path) is copied into that form first, at ~2 us. The solver's constants travel as two
flat buffers (:func:`pipeline.mpc.dense_kernel.pack`).
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg

from pipeline import validation
from pipeline.mpc.dense_kernel import (
    _STATUS_BAD_P,
    _STATUS_BAD_SHAPE,
    _STATUS_BAD_SIDE,
    _STATUS_BAD_WARM,
    _STATUS_EMPTY_ROW,
    _STATUS_NAN_BOUND,
    _STATUS_NO_START,
    _STATUS_OTHER_MATRICES,
    DESCRIPTOR_FIELDS,
    _solve,
    _solve_c,
    _unpack,
    pack,
)
from pipeline.mpc.pldp import (
    STATUS_INFEASIBLE,
    STATUS_ITERATION_LIMIT,
    STATUS_OPTIMAL,
    InfeasibleQPError,
    Solution,
)

ENTRY_VERSION = 2
"""The version of pipeline/mpc/_entry.c this module calls (its ``VERSION``): raised with any change of its API."""


def _usable_entry(module):
    """``module`` (the built C entry) if it is this version's (its ``VERSION`` and call descriptor), else None with
    a warning: a build left from another version would be called with other arguments."""
    if module is None:
        return None
    if getattr(module, "VERSION", None) != ENTRY_VERSION \
            or getattr(module, "DESCRIPTOR_FIELDS", None) != DESCRIPTOR_FIELDS:
        warnings.warn("pipeline/mpc/_entry.c was built from another version of blink: run `pip install -e .` again; "
                      "until then PLDP's general solver calls its kernel through numba", RuntimeWarning, stacklevel=2)
        return None
    return module


try:  # the C entry (setup.py builds it if it can; without it, numba's dispatcher: the same answers, slower)
    from pipeline.mpc import _entry
except ImportError:  # pragma: no cover - an install without a C compiler
    _entry = None
_entry = _usable_entry(_entry)

__all__ = ["STATUS_ITERATION_LIMIT", "STATUS_OPTIMAL", "DenseSolver", "InfeasibleQPError", "solve_problem",
           "solve_qp"]

_NO_LIMIT = 2 ** 62
"""An iteration limit no solve reaches: a larger ``max_iter`` (also one beyond int64) becomes this."""
_PAIRING_MAX_ROWS = 4000
"""Above this many rows the parallel-row search (an m x m product) is skipped: rows are kept as given."""
_CACHE_SIZE = 8
_DUAL_MAX_ROWS = 2000
"""Merged rows up to which the solver keeps K = C C^T (32 MB at 2 000) for the dual start."""
_NO_MATRIX, _NO_START, _NO_ROWS = np.empty((0, 0)), np.empty(0), np.empty(0, dtype=np.int64)
"""The compiled call's empty arguments: no matrices to check, no start point, no start rows."""


def _parallel_rows(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Merge rows of A that are multiples of one another, two by two.

    Returns (prim (r,), sec (r,), scale (r,), merged_of (m,), factor_of (m,)): merged row j is A[prim[j]], and
    A[sec[j]] = scale[j] A[prim[j]] when sec[j] >= 0; user row o is factor_of[o] times merged row merged_of[o].
    Rows are multiples when they agree to 4 ulps of their largest entry after scaling.
    """
    m = A.shape[0]
    norms = np.linalg.norm(A, axis=1)
    partner = np.full(m, -1)
    factor = np.ones(m)
    if 1 < m <= _PAIRING_MAX_ROWS:
        unit = np.divide(A, norms[:, None], out=np.zeros_like(A), where=norms[:, None] > 0)
        cos = np.abs(np.triu(unit @ unit.T, 1))
        for i, j in np.argwhere(cos > 1 - 1e-12):
            if partner[i] >= 0 or partner[j] >= 0 or i == j:
                continue
            k = float(A[j] @ A[i]) / float(A[i] @ A[i])
            if np.abs(A[j] - k * A[i]).max() <= 4 * np.finfo(float).eps * np.abs(A[j]).max():
                partner[i], partner[j], factor[j] = j, i, k
    prim = np.array([o for o in range(m) if partner[o] < 0 or partner[o] > o], dtype=np.int64)
    sec = np.array([partner[o] if partner[o] > o else -1 for o in prim], dtype=np.int64)
    scale = np.array([factor[s] if s >= 0 else 1.0 for s in sec])
    merged_of = np.empty(m, dtype=np.int64)
    merged_of[prim] = np.arange(prim.size)
    merged_of[sec[sec >= 0]] = np.flatnonzero(sec >= 0)
    return prim, sec, scale, merged_of, factor


class DenseSolver:
    """PLDP for the QPs  min 1/2 u^T Q u + p^T u  s.t.  lb <= A u <= ub  with this Q and A (any p and bounds).

    Args:
        Q: (n, n) symmetric positive definite Hessian (a non-convex or singular Q is refused: ``ValueError``).
        A: (m, n) constraint rows (m may be 0); parallel rows are merged into one double-sided row.
        pair_rows: merge parallel rows (False: every row as given, e.g. to measure what the merge saves).
        tol: multiplier tolerance of the optimality check (the kernel's).
    """

    def __init__(self, Q: np.ndarray, A: np.ndarray, *, pair_rows: bool = True, tol: float = 1e-10):
        Q, A = np.asarray(Q, dtype=np.float64), np.asarray(A, dtype=np.float64)
        n = Q.shape[0] if Q.ndim == 2 else -1
        if Q.ndim != 2 or Q.shape != (n, n) or n == 0:
            raise ValueError(f"Q must be a square (n, n) matrix with n >= 1, got shape {Q.shape}")
        if A.ndim != 2 or A.shape[1] != n:
            raise ValueError(f"shapes do not match: A {A.shape} for Q {Q.shape} (A must be (m, {n}))")
        for name, x in (("Q", Q), ("A", A)):
            if not np.all(np.isfinite(x)):
                raise ValueError(f"{name} has non-finite entries")
        scale = max(np.abs(Q).max(), 1e-300)
        if np.abs(Q - Q.T).max() > 1e-10 * scale:
            raise ValueError(f"Q must be symmetric (largest |Q - Q^T| = {np.abs(Q - Q.T).max():.3g})")
        Q_user = Q  # the caller's Q, kept for the cache; the factor is of its symmetric part
        Q = 0.5 * (Q + Q.T)
        smallest = float(np.linalg.eigvalsh(Q)[0])
        if smallest < -1e-12 * scale:
            raise ValueError(f"Q is not positive semidefinite (smallest eigenvalue {smallest:.3g}): the QP is "
                             "non-convex; PLDP solves convex QPs with Q positive definite")
        try:
            L = np.linalg.cholesky(Q)
        except np.linalg.LinAlgError:
            L = None
        if L is None or smallest <= 1e-14 * scale:
            raise ValueError(f"Q is singular (smallest eigenvalue {smallest:.3g}): PLDP needs Q positive definite "
                             "(a strictly convex QP); add a small multiple of the identity")
        self.n, self.m_user = n, A.shape[0]
        if pair_rows:
            self.prim, self.sec, self.scale, self.merged_of, self.factor_of = _parallel_rows(A)
        else:
            m = A.shape[0]
            self.prim, self.sec, self.scale = np.arange(m), np.full(m, -1), np.ones(m)
            self.merged_of, self.factor_of = np.arange(m), np.ones(m)
        self._tol = validation.positive("tol", tol)
        self.Linv = np.ascontiguousarray(scipy.linalg.solve_triangular(L, np.eye(n), lower=True))
        self.C = np.ascontiguousarray((A[self.prim] @ self.Linv.T).reshape(self.prim.size, n))
        # K = C C^T for the dual start's Gram entries (one lookup instead of an n-term product), up to
        # _DUAL_MAX_ROWS rows (m^2 doubles); beyond, the elastic start alone
        K = self.C @ self.C.T if self.m <= _DUAL_MAX_ROWS else np.empty((0, 0))
        self._consts, self._index = pack(Q_user, A, self.Linv, np.ascontiguousarray(L.T), self.C, K, self.prim,
                                         self.sec, self.scale, self.merged_of, self.factor_of)
        views = _unpack(self._consts, self._index)  # read-only views of the buffers: Q and A as given, and K
        self.Q, self.A, self.K = views[3], views[4], views[11] if views[11].shape[0] else np.empty((0, 0))
        self.Q.flags.writeable = self.A.flags.writeable = self.K.flags.writeable = False
        self._cap = min(self.m, n) + 2  # the working set, or the rows at fault of an infeasible QP
        self._max_iter = 10 * (n + self.m)
        self._entry = self._new_entry()

    def _new_entry(self):
        """The C entry of this solver's plain calls (:mod:`pipeline.mpc._entry`), or None (numba's entry only)."""
        return None if _entry is None else _entry.Entry(self._consts, self._index, self._max_iter, self.tol,
                                                        _solve_c.address, Solution)

    def __getstate__(self) -> dict:
        """A pickled or copied solver leaves its C entry behind (it holds raw addresses) and makes its own."""
        return {name: value for name, value in self.__dict__.items() if name != "_entry"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._entry = self._new_entry()

    @property
    def tol(self) -> float:
        """Multiplier tolerance of the optimality check (fixed: the C entry keeps it)."""
        return self._tol

    @property
    def m(self) -> int:
        """Number of rows after merging parallel ones."""
        return self.C.shape[0]

    def matches(self, Q: np.ndarray, A: np.ndarray) -> bool:
        """Whether this solver is the one for (Q, A) (same shapes and entries)."""
        return Q.shape == self.Q.shape and A.shape == self.A.shape and np.array_equal(Q, self.Q) \
            and np.array_equal(A, self.A)

    def solve(self, p: np.ndarray, lb: np.ndarray, ub: np.ndarray, *, warm_start: Solution | np.ndarray | None = None,
              max_iter: int | None = None, exact: bool = True) -> Solution:
        """Solve the QP with linear term p (n,) and bounds lb, ub (m,) (+-inf allowed, lb = ub for an equality).

        ``warm_start``: the previous :class:`Solution` (its u and active set start this solve) or a point u (n,).
        Returns a :class:`Solution` whose ``active`` / ``sides`` / ``multipliers`` are in the user's rows (a row
        merged with a parallel one reports the row that sets the active bound). Raises
        :class:`InfeasibleQPError` (with ``rows``) if the constraints cannot all hold, ``ValueError`` for bad
        input.
        """
        if max_iter is None and self._entry is not None:
            solution = self._entry.solve(False, None, None, p, lb, ub, warm_start, exact)
            if type(solution) is Solution:
                return solution
        return self._solve(False, _NO_MATRIX, _NO_MATRIX, p, lb, ub, warm_start, max_iter, exact)

    def _solve(self, check, Q, A, p, lb, ub, warm_start, max_iter, exact) -> Solution | None:
        """:meth:`solve`, checking first (in the compiled call, if ``check``) that (Q, A) are this solver's: None
        if they are not. The fast path hands the arguments to the compiled call as they are;
        anything its signature refuses (a list, another dtype, a strided or read-only array) is converted and
        validated by :meth:`_converted`, and the call made again."""
        u_start, start_rows, start_sides = _NO_START, _NO_ROWS, _NO_ROWS
        if isinstance(warm_start, Solution):  # its active set, from the unconstrained optimum (see the module)
            if warm_start.active is not None and warm_start.sides is not None:
                start_rows, start_sides = warm_start.active, warm_start.sides
        elif warm_start is not None:
            u_start = warm_start
        if type(exact) is not bool:  # None, 0.5 or a string would read as a silent True or False
            if not isinstance(exact, np.bool_):
                raise ValueError(f"exact must be True or False, got {exact!r}")
            exact = bool(exact)
        dual = exact and max_iter is None  # an iteration limit asks for a feasible point: the primal start
        if max_iter is None:
            max_iter = self._max_iter
        elif type(max_iter) is not int or max_iter < 0:  # (a bool is not an int here)
            if not isinstance(max_iter, (int, np.integer)) or isinstance(max_iter, bool) or max_iter < 0:
                raise ValueError(f"max_iter must be a non-negative integer, got {max_iter!r}")
            max_iter = min(int(max_iter), _NO_LIMIT)
        elif max_iter > _NO_LIMIT:  # beyond int64: no limit a solve can reach
            max_iter = _NO_LIMIT
        out_f, out_i = np.empty(self.n + self._cap), np.empty(2 * self._cap, dtype=np.int64)
        args = [check, Q, A, p, lb, ub, u_start, start_rows, start_sides, max_iter, exact]
        try:
            status, iterations, k, bad = _solve(self._consts, self._index, *args, self.tol, dual, out_f, out_i)
        except TypeError:
            args = self._converted(*args)
            status, iterations, k, bad = _solve(self._consts, self._index, *args, self.tol, dual, out_f, out_i)
        if status == _STATUS_OTHER_MATRICES:
            return None
        if status == _STATUS_NO_START:  # the elastic phase could not decide: a linear program referees
            lb, ub = args[4], args[5]
            start = _lp_point(self.A, np.asarray(lb, dtype=np.float64), np.asarray(ub, dtype=np.float64))
            if start is None:
                raise InfeasibleQPError("the constraints cannot all hold (a linear program finds no point; the "
                                        "rows at fault were not identified)")
            args[6:9] = start, _NO_ROWS, _NO_ROWS
            status, more, k, bad = _solve(self._consts, self._index, *args, self.tol, False, out_f, out_i)
            iterations += more
        if status >= STATUS_INFEASIBLE:
            self._raise(status, out_i[:k], out_i[k:2 * k], bad, iterations, *args[3:7])
        n = self.n
        return Solution(out_f[:n], out_i[:k], out_i[k:2 * k], iterations, status, out_f[n:n + k])

    @staticmethod
    def _converted(check, Q, A, p, lb, ub, u_start, start_rows, start_sides, max_iter, exact) -> list:
        """The arguments of a call the compiled signature refused, as C-contiguous float64 / int64 arrays and
        Python scalars, or a ``ValueError`` naming the one that cannot be."""
        def array(x, dtype, ndim, name):
            _refuse_complex(x, name)
            try:
                out = np.array(x, dtype=dtype, order="C")  # a copy: also of a read-only array
                whole = dtype is not np.int64 or np.array_equal(out, np.asarray(x))  # not 2.7 read as row 2
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be a numeric array, got {type(x).__name__}") from None
            if out.ndim != ndim:
                raise ValueError(f"shapes do not match: {name} has shape {out.shape}, a {ndim}-D array is needed")
            if not whole:
                raise ValueError(f"{name} must hold integers")
            return out

        Q, A = (array(Q, np.float64, 2, "Q"), array(A, np.float64, 2, "A")) if check else (_NO_MATRIX, _NO_MATRIX)
        p, lb, ub = (array(x, np.float64, 1, name) for x, name in ((p, "p"), (lb, "lb"), (ub, "ub")))
        u_start = array(u_start, np.float64, 1, "warm_start")
        start_rows = array(start_rows, np.int64, 1, "warm_start.active")
        start_sides = array(start_sides, np.int64, 1, "warm_start.sides")
        return [bool(check), Q, A, p, lb, ub, u_start, start_rows, start_sides, max_iter, bool(exact)]

    def _raise(self, status: int, rows: np.ndarray, sides: np.ndarray, bad: int, iterations: int, p, lb, ub,
               u_start) -> None:
        """The one-line error of a failed call."""
        if status == _STATUS_BAD_SHAPE:
            raise ValueError(f"shapes do not match: p {np.shape(p)} for n = {self.n}, lb {np.shape(lb)} and ub "
                             f"{np.shape(ub)} for m = {self.m_user}")
        if status == _STATUS_BAD_WARM:
            if np.size(u_start):
                raise ValueError(f"warm_start must be a finite ({self.n},) point or a Solution of this QP's size")
            raise ValueError("warm_start: a Solution whose active and sides differ in shape")
        if status == _STATUS_BAD_P:
            raise ValueError(f"p has non-finite entries (p[{bad}])")
        if status == _STATUS_BAD_SIDE:
            raise ValueError(f"warm_start: a Solution's sides must be +1 or -1 (sides[{bad}])")
        if status == _STATUS_NAN_BOUND:
            raise ValueError(f"row {bad}: a bound is NaN (use -inf / inf for a free side)")
        if status == _STATUS_EMPTY_ROW:
            raise InfeasibleQPError(f"row {bad}: lower bound {lb[bad]} above upper bound {ub[bad]}: no feasible "
                                    "point", rows=((bad, -1), (bad, 1)))
        if status == _STATUS_NO_START:
            raise ValueError(f"PLDP found no feasible start in {iterations} iterations, not even from a linear "
                             "program's feasible point (ill-conditioned constraints?)")
        labels = ", ".join(f"{'upper' if s > 0 else 'lower'} bound of row {o}" for o, s in zip(rows, sides))
        raise InfeasibleQPError(f"the constraints cannot all hold: {labels or 'no row identified'} conflict",
                                rows=tuple(zip(rows.tolist(), sides.tolist())))



def _lp_point(A: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray | None:
    """A point with lb <= A u <= ub (HiGHS through scipy), or None if there is none: the referee when the elastic
    phase can neither reach a feasible point nor prove infeasibility (off the hot path: none of the test sequences
    needs it)."""
    from scipy.optimize import linprog

    finite_ub, finite_lb = np.isfinite(ub), np.isfinite(lb)
    res = linprog(np.zeros(A.shape[1]), A_ub=np.vstack([A[finite_ub], -A[finite_lb]]),
                  b_ub=np.concatenate([ub[finite_ub], -lb[finite_lb]]), bounds=[(None, None)] * A.shape[1],
                  method="highs")
    return np.asarray(res.x, dtype=np.float64) if res.status == 0 else None


_SOLVERS: list[DenseSolver] = []
"""The last few solvers :func:`solve_qp` built, most recent first."""


def cached_solver(Q: np.ndarray, A: np.ndarray) -> DenseSolver:
    """The :class:`DenseSolver` of (Q, A): one of the last ``_CACHE_SIZE`` built (compared byte for byte), or a
    new one."""
    for i, solver in enumerate(_SOLVERS):
        if solver.matches(Q, A):
            if i:
                _SOLVERS.insert(0, _SOLVERS.pop(i))
            return solver
    solver = DenseSolver(Q, A)
    _SOLVERS.insert(0, solver)
    del _SOLVERS[_CACHE_SIZE:]
    return solver


def _refuse_complex(x, name: str) -> None:
    """``ValueError`` if x holds complex numbers: numpy would drop their imaginary parts with only a warning."""
    if np.iscomplexobj(x):
        raise ValueError(f"{name} must be real numbers, got complex values")


def _real(x, name: str) -> np.ndarray:
    """x as a float64 array, or ``ValueError`` if it holds complex numbers."""
    _refuse_complex(x, name)
    return np.asarray(x, dtype=np.float64)


def solve_qp(Q, p, A, lb, ub, *, warm_start=None, max_iter: int | None = None, exact: bool = True,
             return_solution: bool = False):
    """Solve min 1/2 u^T Q u + p^T u s.t. lb <= A u <= ub with PLDP; returns u (n,) (or the :class:`Solution`).

    The solver of (Q, A) is kept between calls (:func:`cached_solver`), so a sequence of QPs with the same
    matrices pays the factorisation and the row pairing once. ``warm_start``: the previous :class:`Solution` or a
    point u. Raises :class:`InfeasibleQPError` (with ``rows``) if the constraints cannot all hold; ``max_iter``
    stops early at a feasible point (status ``STATUS_ITERATION_LIMIT``).
    """
    # the most recent solver first, its (Q, A) compared inside the compiled call (a sequence's hot path; its plain
    # calls are answered in C before they reach this function, see below)
    solution = _SOLVERS[0]._solve(True, Q, A, p, lb, ub, warm_start, max_iter, exact) if _SOLVERS else None
    if solution is None:
        Q, A = _real(Q, "Q"), _real(A, "A")
        if Q.ndim != 2 or A.ndim != 2:
            raise ValueError(f"shapes do not match: Q {Q.shape} and A {A.shape} must be matrices")
        solution = cached_solver(Q, A).solve(p, lb, ub, warm_start=warm_start, max_iter=max_iter, exact=exact)
    return solution if return_solution else solution.u


_solve_qp_python = solve_qp
if _entry is not None:  # its plain calls answered in C (the same answer, ~0.2 us less than a Python function with
    solve_qp = _entry.SolveQP(_solve_qp_python, globals())  # keywords); every other call, and its signature and
    # docstring, are the Python function's (pipeline/mpc/_entry.c)


def _stacked(problem) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """(P, q, rows, lower, upper, kinds) of a qpsolvers Problem in the double-sided form: the rows of G (at most
    h), of A (equal to b), then one identity row per variable if the problem has lb or ub."""
    P, q, G, h, A, b, lb, ub = (None if x is None else _real(x.toarray() if hasattr(x, "toarray") else x, name)
                                for x, name in zip(problem.unpack(), ("P", "q", "G", "h", "A", "b", "lb", "ub")))
    P = np.atleast_2d(P)
    q = q.reshape(-1)
    n = q.size
    blocks, lower, upper, kinds = [], [], [], []
    if G is not None:
        G = np.asarray(G, dtype=np.float64).reshape(-1, n)
        blocks.append(G)
        h = np.asarray(h, dtype=np.float64).reshape(-1)
        lower.append(np.full(h.size, -np.inf))
        upper.append(h)
        kinds += ["G"] * G.shape[0]
    if A is not None:
        A = np.asarray(A, dtype=np.float64).reshape(-1, n)
        b = np.asarray(b, dtype=np.float64).reshape(-1)
        blocks.append(A)
        lower.append(b)
        upper.append(b)
        kinds += ["A"] * A.shape[0]
    if lb is not None or ub is not None:
        blocks.append(np.eye(n))
        lower.append(np.full(n, -np.inf) if lb is None else np.asarray(lb, dtype=np.float64).reshape(-1))
        upper.append(np.full(n, np.inf) if ub is None else np.asarray(ub, dtype=np.float64).reshape(-1))
        kinds += ["box"] * n
    rows = np.vstack(blocks) if blocks else np.zeros((0, n))
    lo = np.concatenate(lower) if lower else np.zeros(0)
    hi = np.concatenate(upper) if upper else np.zeros(0)
    return P, q, rows, lo, hi, kinds


def solve_problem(problem, *, warm_start=None, max_iter: int | None = None, exact: bool = True):
    """Solve a ``qpsolvers.Problem`` with PLDP; returns a ``qpsolvers.Solution`` (x, obj, y, z, z_box, found).

    Multipliers follow qpsolvers: P x + q + G^T z + A^T y + z_box = 0, z >= 0, z_box < 0 where a lower bound is
    active. Sparse matrices are made dense (PLDP here is a dense solver). An infeasible problem returns
    ``found=False`` with ``extras["infeasible_rows"]`` naming the constraints at fault (``"G[3]"``, ``"A[0]"``,
    ``"lb[2]"``...); ``extras`` also holds ``iterations`` and ``status``. ``warm_start``: a previous Solution's x
    (or a point). A non-convex or singular P, or inconsistent shapes, raise ``ValueError``.
    """
    from qpsolvers import ProblemError
    from qpsolvers import Solution as QPSolution

    try:
        problem.check_constraints()
    except ProblemError as exc:
        raise ValueError(f"problem: {exc}") from None
    P, q, rows, lo, hi, kinds = _stacked(problem)
    if P.shape != (q.size, q.size) or lo.shape != (rows.shape[0],) or hi.shape != lo.shape:
        raise ValueError(f"problem: shapes do not match: P {P.shape}, q {q.shape}, {rows.shape[0]} constraint rows")
    if warm_start is not None and hasattr(warm_start, "x"):
        warm_start = warm_start.x
    result = QPSolution(problem)
    try:
        sol = cached_solver(P, rows).solve(q, lo, hi, warm_start=warm_start, max_iter=max_iter, exact=exact)
    except InfeasibleQPError as exc:
        start = {kind: kinds.index(kind) for kind in set(kinds)}
        labels = [(f"{'ub' if side > 0 else 'lb'}[{row - start['box']}]" if kinds[row] == "box"
                   else f"{kinds[row]}[{row - start[kinds[row]]}]") for row, side in exc.rows]
        result.found = False
        result.extras = {"infeasible_rows": labels, "message": str(exc)}
        return result
    signed = np.zeros(rows.shape[0])
    signed[sol.active] = sol.sides * sol.multipliers
    kinds_arr = np.array(kinds)
    result.found = True
    result.x = sol.u
    result.obj = float(0.5 * sol.u @ P @ sol.u + q @ sol.u)
    result.z = signed[kinds_arr == "G"] if problem.G is not None else np.empty(0)
    result.y = signed[kinds_arr == "A"] if problem.A is not None else np.empty(0)
    result.z_box = signed[kinds_arr == "box"] if (problem.lb is not None or problem.ub is not None) else np.empty(0)
    result.extras = {"iterations": sol.iterations, "status": sol.status}
    return result
