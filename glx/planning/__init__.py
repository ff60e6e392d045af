"""Single-shooting planning through the GP mean: objectives and L-BFGS-B."""

from glx.planning.base import Objective, Planner, PlanResult, Residuals, SumOfSquares
from glx.planning.lbfgsb import LbfgsbPlanner
from glx.planning.objectives import point_entropy, reach_cost, trajectory_entropy

__all__ = ["LbfgsbPlanner", "Objective", "PlanResult", "Planner", "Residuals", "SumOfSquares",
           "point_entropy", "reach_cost", "trajectory_entropy"]
