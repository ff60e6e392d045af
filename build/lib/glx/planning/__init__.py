"""Single-shooting planning through the GP mean: objectives and L-BFGS-B."""

from glx.planning.base import Objective, Planner, PlanResult
from glx.planning.lbfgsb import LbfgsbPlanner
from glx.planning.objectives import point_entropy, reach_cost, trajectory_entropy

__all__ = ["LbfgsbPlanner", "Objective", "PlanResult", "Planner", "point_entropy",
           "reach_cost", "trajectory_entropy"]
