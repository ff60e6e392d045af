"""Evaluation of learned models: eqs. 20-26 of the paper."""

from glx.evaluation.evaluator import Evaluator
from glx.evaluation.metrics import exploration_ratio, gaussian_entropy, mape, rmse

__all__ = ["Evaluator", "exploration_ratio", "gaussian_entropy", "mape", "rmse"]
