"""Footstep planning with the model: weighted A* over step transitions that the evaluator accepts (#16)."""

from pipeline.planner.astar import Obstacle, Plan, PlannerParams, plan

__all__ = ["Obstacle", "Plan", "PlannerParams", "plan"]
