"""Single-shooting planning through the GP mean: objectives and L-BFGS-B."""

from glx.planning.base import Planner, PlanResult
from glx.planning.lbfgsb import LbfgsbPlanner
from glx.planning.objectives import (
    mean_rollout,
    point_entropy,
    reach_cost,
    trajectory_entropy,
)

__all__ = ["LbfgsbPlanner", "PlanResult", "Planner", "mean_rollout", "point_entropy",
           "reach_cost", "trajectory_entropy"]
