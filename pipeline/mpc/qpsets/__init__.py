"""Sequences of QPs of other controllers, to try a QP solver on more than our own walks.

Each generator writes out, from its published formulation, the condensed QP of a model predictive controller at
every instant of a closed-loop run (the first input of each exact solution applied to the model), in the form of
qpsolvers' ``Problem`` (minimise 1/2 x^T P x + q^T x s.t. G x <= h, A x = b, lb <= x <= ub):

* :func:`.lipm.sagittal_walk`: the sagittal linear-inverted-pendulum walking MPC of Wieber (2006), jerk inputs,
  ZMP bounds as one-sided rows that pair up into double-sided ones;
* :func:`.lipm.planar_walk`: its 2-D version on a turning walk, the ZMP in rotated foot rectangles (four one-sided
  rows per sample coupling both axes);
* :func:`.wip.balance`: the balancing MPC of a wheeled inverted pendulum (cart-pole linearisation), input bounds
  as one-sided rows, or as simple bounds with a terminal equality constraint.

:mod:`.qpfile` reads and writes them (HDF5, ``blink.qp_sequence`` version 1).
"""

from pipeline.mpc.qpsets.sequence import QPSequence

__all__ = ["QPSequence"]
