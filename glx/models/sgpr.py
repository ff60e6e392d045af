"""A sparse GP dynamics model: Titsias' collapsed bound on inducing points from the data.

For long explorations (thousands of transitions), where the exact GP's O(N^3) fit and
O(N^2) predictor no longer fit an iteration's budget. Everything but the fit's
objective and the predictor's factors is the exact GP's (``ExactGPModel``: the input
and outcome transforms, delta targets, dropped inputs, the fallback policy and the fit
report), so the two models are interchangeable in every method and system.

Per output ``j`` (its own ARD kernel, eq. 2) and inducing inputs ``Z_j`` (``M`` of the
training inputs, chosen by greedy variance selection, i.e. a pivoted Cholesky factor
of ``K_XX``, under the previous fit's hyperparameters; Burt, Rasmussen & van der Wilk
2020), with ``Q = K_XZ K_ZZ^-1 K_ZX``:

* the fit maximises Titsias' (2009) bound
  ``F = log N(y | 0, Q + s2 I) - tr(K_XX - Q) / (2 s2)`` by the same batched L-BFGS-B
  as the exact fit (``glx.optim``); with ``Z = X`` it is eq. 3;
* prediction: ``mu(z) = k(z, Z) A^-1 K_ZX y / s2`` and
  ``cov(a, b) = k(a, b) - k(a, Z) (K_ZZ^-1 - A^-1) k(Z, b)`` with
  ``A = K_ZZ + K_ZX K_XZ / s2`` (the optimal variational posterior), held in the exact
  predictor's form (``ExactPredictor`` on the ``M`` inducing inputs, its variance
  factor ``G`` with ``G G' = K_ZZ^-1 - A^-1``), so the fused mean rollout, its
  hand-written backward, its Jacobian and the joint covariances all apply unchanged:
  mean ``O(M)`` and variance ``O(M^2)`` per point.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from torch import Tensor

from glx.models.exact_gp import ExactGPModel
from glx.models.fitting import FitOutcome, FitStatus, Hyper
from glx.models.kernels import centre, se_cross_kernel, se_kernel
from glx.models.predictor import ExactPredictor
from glx.optim import minimize_batched

#: relative jitters on K_ZZ's diagonal, tried in turn where its Cholesky factor fails
#: (inducing points are training points: distinct, but close ones make K_ZZ near
#: singular); the smallest keeps ``Z = X`` within 1e-6 of the exact posterior
JITTERS = (1e-10, 1e-8, 1e-6, 1e-4)


def _chol_kzz(k_zz: Tensor, outputscale: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Cholesky factors of ``K_ZZ`` (`b x M x M`) with the smallest jitter that works per
    problem; also the factors' ``info`` (nonzero: none worked) and the jitter added to
    each problem's diagonal (`b`, in the kernel's units)."""
    eye = torch.eye(k_zz.shape[-1], dtype=k_zz.dtype)
    chol, info = torch.linalg.cholesky_ex(k_zz + JITTERS[0] * outputscale[:, None, None] * eye)
    jitter = JITTERS[0] * outputscale.clone()
    for rel in JITTERS[1:]:
        bad = info != 0
        if not bool(bad.any()):
            break
        retry, info_r = torch.linalg.cholesky_ex(
            k_zz[bad] + rel * outputscale[bad][:, None, None] * eye)
        chol, info = chol.clone(), info.clone()
        chol[bad], info[bad], jitter[bad] = retry, info_r, rel * outputscale[bad]
    return chol, info, jitter


def greedy_inducing(z: Tensor, lengthscale: Tensor, outputscale: Tensor, m_points: int
                    ) -> Tensor:
    """Indices of ``m_points`` inputs per output by greedy variance selection.

    Each step takes the input whose variance given the ones chosen so far is largest
    (a pivoted Cholesky factorisation of ``K_XX``), so the chosen set covers the data
    where the kernel sees them as different.

    Args:
        z: inputs in the GP's units, `N x D`; lengthscale `m x D`, outputscale `m`.

    Returns:
        `m x M` indices (``M = min(m_points, N)``).
    """
    n, m = len(z), len(outputscale)
    count = min(int(m_points), n)
    zs, _, sq = centre(z[None] / lengthscale[:, None, :])  # m x N x D
    residual = outputscale[:, None].expand(m, n).clone()
    factor = torch.zeros(m, n, count, dtype=z.dtype)
    chosen = torch.zeros(m, count, dtype=torch.long)
    rows = torch.arange(m)
    for i in range(count):
        pick = residual.argmax(-1)
        chosen[:, i] = pick
        col = se_cross_kernel(zs, sq, zs[rows, pick][:, None], sq[rows, pick][:, None],
                              outputscale)[..., 0]  # m x N
        col = col - (factor[:, :, :i] * factor[rows, pick, :i][:, None, :]).sum(-1)
        col = col / residual[rows, pick].clamp_min(1e-300).sqrt()[:, None]
        factor[:, :, i] = col
        residual = (residual - col * col).clamp_min(0.0)
        residual[rows, pick] = -1.0  # never again
    return chosen


def titsias_bound(z: Tensor, y: Tensor, inducing: Tensor, log_params: Tensor) -> Tensor:
    """Titsias' collapsed bound for a batch of problems (eq. 3 when ``Z = X``).

    Args:
        z: inputs `N x D`; y: targets `b x N`; inducing: indices into ``z``, `b x M`;
        log_params: `b x (D+2)`, ``[log l_1..l_D, log sf2, log s2]``.

    Returns:
        `b`; differentiable (autograd). NaN where a factor does not exist.
    """
    n, d = z.shape
    e = log_params.exp()
    ls, sf2, sn2 = e[:, :d], e[:, d], e[:, d + 1]
    zs, _, sq = centre(z[None] / ls[:, None, :])  # b x N x D
    rows = torch.arange(len(y))[:, None]
    zi, si = zs[rows, inducing], sq[rows, inducing]  # b x M x D
    eye = torch.eye(inducing.shape[1], dtype=z.dtype)
    k_zx = se_cross_kernel(zi, si, zs, sq, sf2)  # b x M x N
    chol, info, _ = _chol_kzz(se_kernel(zi, si, sf2), sf2)
    phi = torch.linalg.solve_triangular(chol, k_zx, upper=False)  # b x M x N
    inner = eye + phi @ phi.transpose(-1, -2) / sn2[:, None, None]
    chol_b, info_b = torch.linalg.cholesky_ex(inner)
    c = torch.linalg.solve_triangular(chol_b, (phi @ y[..., None]), upper=False)[..., 0]
    bound = (-0.5 * n * math.log(2 * math.pi) - 0.5 * n * sn2.log()
             - chol_b.diagonal(dim1=-2, dim2=-1).log().sum(-1)
             - 0.5 * (y * y).sum(-1) / sn2 + 0.5 * (c * c).sum(-1) / sn2**2
             - 0.5 * (n * sf2 - (phi * phi).sum((-1, -2))) / sn2)
    ok = (info == 0) & (info_b == 0)
    return torch.where(ok, bound, torch.full_like(bound, float("nan")))


class SparseGPModel(ExactGPModel):
    """Independent sparse GPs (SGPR), one per GP-state dimension; see the module docstring.

    Args:
        n_inducing: ``M``, inducing inputs per output (all training inputs while
            ``N <= M``: the exact GP).
        Others as ``ExactGPModel`` (``fitter`` must be ``batched``; ``fit_starts``
            counts the initial and the previous values only).
    """

    def __init__(self, *, n_inducing: int = 256, **kwargs: Any) -> None:
        if kwargs.get("fitter", "batched") != "batched":
            raise ValueError("model.fitter: the sparse GP fits its bound with the batched "
                             f"fitter only, got {kwargs['fitter']!r}")
        super().__init__(**kwargs)
        if isinstance(n_inducing, bool) or not isinstance(n_inducing, int) or n_inducing < 1:
            raise ValueError(f"model.n_inducing must be an integer >= 1, got {n_inducing!r}")
        self.n_inducing = n_inducing
        #: indices of each output's inducing inputs among the training data, `m x M`
        self.inducing: Tensor | None = None
        #: the inducing set chosen by the running fit, taken over by _set_hyperparameters
        self._pending_inducing: Tensor | None = None

    def _fit_batched(self, z: Tensor, ys: Tensor, initial: Hyper,
                     previous: Hyper | None) -> tuple[Hyper, FitOutcome]:
        m, d = ys.shape[0], z.shape[-1]
        select = previous if previous is not None else initial
        inducing = greedy_inducing(z, *select[:2], self.n_inducing)
        pack = self._packed
        # labelled as the exact GP's best_start: 0 the initial values, 1 the previous fit
        labels, starts = [0], [pack(initial)]
        if previous is not None:
            warm_only = self.fit_warm_above is not None and len(z) > self.fit_warm_above
            labels, starts = ([1], [pack(previous)]) if warm_only or self.fit_starts < 2 \
                else ([0, 1], [pack(initial), pack(previous)])
        log_bounds = self._packed_bounds(d).log()
        s = len(starts)
        theta0 = torch.stack(starts, 1).log().clamp(log_bounds[:, 0], log_bounds[:, 1])
        rows_y, rows_z = ys.repeat_interleave(s, 0), inducing.repeat_interleave(s, 0)
        n = len(z)

        def func(x: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            theta = torch.from_numpy(x).requires_grad_(True)
            idx = torch.from_numpy(rows)
            bound = titsias_bound(z, rows_y[idx], rows_z[idx], theta)
            (grad,) = torch.autograd.grad(bound.sum(), theta)
            return (-bound / n).detach().numpy().copy(), (-grad / n).numpy().copy()

        xs, fs, results = minimize_batched(func, theta0.reshape(m * s, -1).numpy(),
                                           [tuple(b) for b in log_bounds.tolist()],
                                           maxiter=self.fit_maxiter, ftol=1e-9, gtol=1e-5,
                                           maxcor=10)
        best = fs.reshape(m, s).argmin(1)
        pick = torch.arange(m) * s + best
        if not bool(torch.isfinite(fs[pick]).all()):
            raise RuntimeError("no start gave a positive-definite inducing-point factor")
        theta = xs[pick].exp()
        self._pending_inducing = inducing
        chosen = [results[r] for r in pick.tolist()]
        statuses = [FitStatus.from_lbfgsb(int(r["status"]), str(r["message"])) for r in chosen]
        outcome = FitOutcome(FitStatus.overall(statuses),
                             "; ".join(sorted({str(r["message"]) for r in chosen})),
                             max(int(r["nit"]) for r in chosen),
                             {"best_start": [labels[b] for b in best.tolist()],
                              "n_inducing": inducing.shape[1]})
        return (theta[:, :d], theta[:, d], theta[:, d + 1]), outcome

    def _set_hyperparameters(self, lengthscale: Tensor, outputscale: Tensor,
                             noise: Tensor) -> None:
        f, u, _ = self._data
        z = self.input_transform(torch.cat([f, u], -1))
        if self._pending_inducing is not None:
            self.inducing, self._pending_inducing = self._pending_inducing, None
        if self.inducing is None or self.inducing.shape[0] != len(outputscale) or \
                int(self.inducing.max()) >= len(z):  # a fallback's hyperparameters
            self.inducing = greedy_inducing(z, lengthscale, outputscale, self.n_inducing)
        y = self.gp_targets()
        self.lengthscale, self.outputscale, self.noise = lengthscale, outputscale, noise
        self.predictor = sparse_predictor(
            torch.cat([f, u], -1), y, self.inducing, self.input_transform.full_lengthscale(
                lengthscale), outputscale, noise, input_scale=self.input_transform.scale,
            output_scale=self.outcome_transform.scale,
            bound=titsias_bound(z, y, self.inducing, torch.cat(
                [lengthscale, outputscale[:, None], noise[:, None]], -1).log()).detach())

    def state(self) -> dict[str, Any]:
        out = super().state()
        out["config"].update(n_inducing=self.n_inducing)
        out["inducing"] = self.inducing
        return out

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> SparseGPModel:
        model = cls(**state["config"])
        model.inducing = state["inducing"]
        data, hp = state["data"], state["hyperparameters"]
        model._data = (data["f"], data["u"], data["f_next"])
        from glx.models.transforms import RmsOutcomeTransform

        model.outcome_transform = RmsOutcomeTransform(hp["y_scale"])
        model._set_hyperparameters(hp["lengthscale"], hp["outputscale"], hp["noise"])
        return model


def sparse_predictor(x: Tensor, y: Tensor, inducing: Tensor, lengthscale: Tensor,
                     outputscale: Tensor, noise: Tensor, *, input_scale: Tensor,
                     output_scale: Tensor, bound: Tensor) -> ExactPredictor:
    """The optimal variational posterior as an ``ExactPredictor`` on the inducing inputs.

    Args:
        x: raw training inputs `N x D`; y: targets in the GP's units `m x N`;
        inducing: `m x M` indices into ``x``; lengthscale `m x D` in units of
        ``x * input_scale`` (``inf`` for a dropped input); outputscale, noise `m`.
    """
    weight = input_scale / lengthscale  # m x D
    xs_all = x[None] * weight[:, None, :]
    rows = torch.arange(len(y))[:, None]
    zs, center, z_sq = centre(xs_all[rows, inducing])  # the inducing inputs, centred
    xs = xs_all - center
    x_sq = (xs * xs).sum(-1)
    m_points = inducing.shape[1]
    eye = torch.eye(m_points, dtype=x.dtype)
    k_zx = se_cross_kernel(zs, z_sq, xs, x_sq, outputscale)  # m x M x N
    chol, info, jitter = _chol_kzz(se_kernel(zs, z_sq, outputscale), outputscale)
    if bool(info.any()):
        raise torch.linalg.LinAlgError("no jitter gave K_ZZ a Cholesky factor")
    phi = torch.linalg.solve_triangular(chol, k_zx, upper=False)
    inner = eye + phi @ phi.transpose(-1, -2) / noise[:, None, None]  # B = L^-1 A L^-T
    chol_b = torch.linalg.cholesky(inner)
    # mean weights: A^-1 K_ZX y / s2 = L^-T B^-1 phi y / s2
    rhs = torch.cholesky_solve(phi @ y[..., None], chol_b) / noise[:, None, None]
    alpha = torch.linalg.solve_triangular(chol.transpose(-1, -2), rhs, upper=True)[..., 0]
    # variance factor: K_ZZ^-1 - A^-1 = L^-T (I - B^-1) L^-1 = G G'
    evals, evecs = torch.linalg.eigh(eye - torch.cholesky_inverse(chol_b))
    root = evecs * evals.clamp_min(0.0).sqrt()[:, None, :]
    g = torch.linalg.solve_triangular(chol.transpose(-1, -2), root, upper=True)
    return ExactPredictor(zs, center, z_sq, weight, outputscale, alpha * output_scale[:, None],
                          g, output_scale**2, noise * output_scale**2, bound,
                          float(jitter.max()))

