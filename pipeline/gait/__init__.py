"""The gait generator: footstep plan, preview control, whole-body IK of one step transition."""

from pipeline.gait.walk import StepTrajectory, walk_step

__all__ = ["StepTrajectory", "walk_step"]
