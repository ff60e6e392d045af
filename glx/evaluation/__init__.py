"""Evaluation of learned models: eqs. 20-26 of the paper and per-iteration diagnostics."""

from glx.evaluation.diagnostics import (
    entropy_sum,
    fit_record,
    plan_diagnostics,
    predicted_path,
    segment_info,
    target_info,
)
from glx.evaluation.evaluator import Evaluator
from glx.evaluation.metrics import exploration_ratio, mape, rmse

__all__ = ["Evaluator", "entropy_sum", "exploration_ratio", "fit_record", "mape",
           "plan_diagnostics", "predicted_path", "rmse", "segment_info", "target_info"]
