"""Adapters of the baseline QP solvers, one module per solver as qpsolvers does, each calling the solver's own
Python API (imported on first use) with one signature: ``<solver>_solve(Q, p, A, lb, ub) -> u`` (n,) for the QP
of :mod:`pipeline.mpc.qp` (minimise 0.5 u^T Q u + p^T u subject to lb <= A u <= ub). PLDP itself is
:mod:`pipeline.mpc.pldp`.

* :mod:`.quadprog`: the exact reference (Goldfarb-Idnani dual active set), optionally with Q's factor;
* :mod:`.daqp`: DAQP (dual active set);
* :mod:`.proxqp`: ProxQP (proxsuite, dense), cold or warm-started from the previous QP;
* :mod:`.osqp`: OSQP (ADMM, sparse).
"""
