"""Evaluation of learned models: eqs. 20-26 of the paper and per-iteration diagnostics."""

from glx.evaluation.diagnostics import entropy_sum, planned_entropy_sum, target_info
from glx.evaluation.evaluator import Evaluator
from glx.evaluation.metrics import exploration_ratio, mape, rmse

__all__ = ["Evaluator", "entropy_sum", "exploration_ratio", "mape", "planned_entropy_sum",
           "rmse", "target_info"]
