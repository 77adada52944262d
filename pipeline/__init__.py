"""blink: footstep feasibility for humanoid robots, learned from really walked steps.

Library layout (lower layers never import upper ones):

* kernels: :mod:`pipeline.gait.preview_control`, :mod:`pipeline.gait.footsteps`, :mod:`pipeline.robot.kinematics`
* robot: :mod:`pipeline.robot.model`
* domain: :mod:`pipeline.gait.walk`
* infrastructure: :mod:`pipeline.params`, :mod:`pipeline.storage`, :mod:`pipeline.validation`
* entry points: :mod:`pipeline.cli` (and the thin scripts in ``stages/``)
"""

__version__ = "0.1.0"
