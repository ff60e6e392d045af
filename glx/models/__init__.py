"""GP dynamics models: fit by exact marginal likelihood, fast exact prediction."""

from glx.models.base import DynamicsModel, gaussian_entropy
from glx.models.exact_gp import ExactGPModel
from glx.models.fitting import FitStatus
from glx.models.predictor import ExactPredictor
from glx.models.transforms import BoundsInputTransform, RmsOutcomeTransform, Targets

__all__ = ["BoundsInputTransform", "DynamicsModel", "ExactGPModel", "ExactPredictor",
           "FitStatus", "RmsOutcomeTransform", "Targets", "gaussian_entropy"]
