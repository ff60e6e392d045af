"""RHC: receding-horizon curiosity, the field's trajectory-level uncertainty sampling."""

from __future__ import annotations

from glx.methods.info import Info
from glx.planning.base import Planner


class Rhc(Info):
    """Receding-horizon curiosity (Schultheis, Belousov, Abdulsamad & Peters, CoRL 2019).

    The iteration's whole rollout from x0, planned through the GP mean to maximise either
    the sum over its steps of the predictive variance shares (``objective="variance_sum"``,
    their ``rhc_us``; ``glx.planning.baselines.variance_share``) or the rollout's joint
    information (``objective="logdet"``, their ``rhc_mvr``, the log-determinant of the
    trajectory's posterior covariance; ``glx.planning.trajectory_information``). The
    reference implementation (``mschulth/rhc``) re-plans once per episode, the horizon
    receding episode by episode, and executes the plan open loop: so does this class by
    default, and ``execution.replan_every=k`` re-plans from the observed state over the
    steps left. (With ``objective="logdet"`` it is ``method=info
    method.objective=logdet``, named apart so a comparison says which it is.)

    Args:
        rollout_length: actions per iteration; T: the horizon (``rollout_length``).
        planner: the optimiser.
        objective: ``variance_sum`` or ``logdet``.
    """

    label, family, order = "rhc", "information", 8
    from_field = True
    in_paper = False

    def __init__(self, *, rollout_length: int, planner: Planner, T: int | None = None,
                 objective: str = "variance_sum",
                 noise_floor: float = 0.0) -> None:
        if objective not in ("variance_sum", "logdet"):
            raise ValueError(f"method.objective must be variance_sum or logdet for rhc, got "
                             f"{objective!r}")
        super().__init__(rollout_length=rollout_length, planner=planner, T=T,
                         objective=objective, noise_floor=noise_floor)
