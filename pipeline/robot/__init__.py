"""The robot model: Talos from example-robot-data, batched kinematics, leg IK."""

from pipeline.robot.model import LegGeometry, RobotModel, configuration_names, load_robot

__all__ = ["LegGeometry", "RobotModel", "configuration_names", "load_robot"]
