"""blink: footstep feasibility for humanoid robots, learned from really walked steps.

Library layout (lower layers never import upper ones):

* kernels: :mod:`pipeline.preview_control`, :mod:`pipeline.footsteps`, :mod:`pipeline.kinematics`
* robot: :mod:`pipeline.robot`
* domain: :mod:`pipeline.gait`
* infrastructure: :mod:`pipeline.params`, :mod:`pipeline.storage`, :mod:`pipeline.validation`
* entry points: :mod:`pipeline.cli` (and the thin scripts in ``stages/``)
"""

__version__ = "0.1.0"
