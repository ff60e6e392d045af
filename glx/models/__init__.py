"""GP dynamics models: fit by exact marginal likelihood, fast exact prediction."""

from glx.models.base import DynamicsModel, model_kwargs
from glx.models.exact_gp import ExactGPModel, ExactPredictor, load_model

__all__ = ["DynamicsModel", "model_kwargs", "ExactGPModel", "ExactPredictor", "load_model"]
