"""GP dynamics models: fit by exact marginal likelihood, fast exact prediction."""

from glx.models.base import DynamicsModel, gaussian_entropy, model_kwargs
from glx.models.exact_gp import ExactGPModel
from glx.models.predictor import ExactPredictor

__all__ = ["DynamicsModel", "ExactGPModel", "ExactPredictor", "gaussian_entropy",
           "model_kwargs"]
