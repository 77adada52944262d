"""The gait generator: footstep plan, preview control, whole-body IK of one step transition."""

from pipeline.gait.footsteps import relative_step
from pipeline.gait.walk import StepTrajectory, walk_step

__all__ = ["StepTrajectory", "relative_step", "walk_step"]
