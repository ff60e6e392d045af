"""glx's one floating-point type and the conversion every component uses.

Everything numeric in glx is float64: GP fits and the exact predictor lose
accuracy quickly in float32 as the number of training points grows (posterior
errors around 1e-4 at N = 1200 against ~1e-10 in float64, measured on this
stack), and the simulators' one-step maps are compared with models to 1e-9.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor

DTYPE = torch.float64


def as_tensor(values: Sequence[float] | Tensor | np.ndarray) -> Tensor:
    """A ``DTYPE`` copy of ``values`` (lists from configs, arrays, tensors)."""
    return torch.as_tensor(np.array(values, dtype=np.float64))
