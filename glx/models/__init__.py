"""GP dynamics models: the exact GP (eq. 3, fast exact prediction) and a sparse GP (SGPR)."""

from glx.models.base import DynamicsModel, gaussian_entropy
from glx.models.exact_gp import ExactGPModel
from glx.models.fitting import FitStatus
from glx.models.predictor import ExactPredictor
from glx.models.sgpr import SparseGPModel
from glx.models.transforms import BoundsInputTransform, RmsOutcomeTransform, Targets

__all__ = ["BoundsInputTransform", "DynamicsModel", "ExactGPModel", "ExactPredictor",
           "FitStatus", "RmsOutcomeTransform", "SparseGPModel", "Targets", "gaussian_entropy"]
