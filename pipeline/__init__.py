"""blink: footstep feasibility for humanoid robots, learned from really walked steps.

Library layout, one subpackage per part, low to high (a part imports only the parts below it and the shared
modules; ``tests/test_layers.py`` checks it, ``docs/architecture.md`` names every module):

* shared modules: :mod:`pipeline.validation`, :mod:`pipeline.fileio`, :mod:`pipeline.params`,
  :mod:`pipeline.storage`, :mod:`pipeline.progress`, :mod:`pipeline.plots`
* :mod:`pipeline.robot`: the Talos model, batched kinematics, closed-form leg IK
* :mod:`pipeline.gait`: footsteps, preview control, ``walk_step`` (x -> StepTrajectory), trajectory files
* :mod:`pipeline.oracle`: the feasibility f (collision, dynamics, constraints), parallel evaluation
* :mod:`pipeline.sampling`: uniform sampling, the box tree, refinement, samples and tree files
* :mod:`pipeline.model`: leaf models and their file, the compact evaluator, evaluation, the registry
* :mod:`pipeline.mpc` (on the shared modules only): LMPC, the QP and its formulas, PLDP, recorded walks,
  one adapter module per baseline solver, the solver benchmark
* entry point: :mod:`pipeline.cli` (the only importer of the thin stage scripts in ``stages/``; imported by none)
"""

__version__ = "0.1.0"
