"""The trajectory objectives a method may maximise, by the name its config gives."""

from __future__ import annotations

from functools import partial

from glx.methods.planned import Score
from glx.planning.objectives import trajectory_entropy, trajectory_information

#: ``method.objective`` -> what is maximised along the scored segment
OBJECTIVES = {
    "entropy_sum": trajectory_entropy,  # the paper's: eq. 8 summed over the steps
    "logdet": trajectory_information,   # the segment's joint information (a log-det)
}


def segment_score(objective: str, start: int = 0) -> Score:
    """The ``Score`` of ``objective`` on the steps from ``start`` on; a clear error for an
    unknown name."""
    if objective not in OBJECTIVES:
        raise ValueError(f"method.objective must be one of {list(OBJECTIVES)}, got "
                         f"{objective!r}")
    return partial(OBJECTIVES[objective], start=start)
