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
  as the exact fit (``glx.models.mll.maximise``), its gradient by hand
  (``titsias_bound_and_grad``); with ``Z = X`` it is eq. 3, and while ``N <= M`` the
  model is the exact GP (its fit and its predictor);
* prediction: ``mu(z) = k(z, Z) A^-1 K_ZX y / s2`` and
  ``cov(a, b) = k(a, b) - k(a, Z) (K_ZZ^-1 - A^-1) k(Z, b)`` with
  ``A = K_ZZ + K_ZX K_XZ / s2`` (the optimal variational posterior), held in the exact
  predictor's form (``ExactPredictor`` on the ``M`` inducing inputs, its variance
  factor ``G`` with ``G G' = K_ZZ^-1 - A^-1``), so the fused mean rollout, its
  hand-written backward, its Jacobian and the joint covariances all apply unchanged:
  mean ``O(M)`` and variance ``O(M^2)`` per point.
"""

from __future__ import annotations

import copy
import math
from typing import Any, NamedTuple

import torch
from torch import Tensor

from glx.models.exact_gp import ExactGPModel
from glx.models.fitting import FitOutcome, Hyper, in_row_chunks
from glx.models.kernels import centre, se_cross_kernel, se_cross_kernel_log, se_kernel
from glx.models.mll import maximise
from glx.models.predictor import ExactPredictor
from glx.models.transforms import RmsOutcomeTransform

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
    # the factor's columns stored as rows (m x M x N), so that each step's correction is
    # one batched matrix-vector product over contiguous rows: about 7x faster than the
    # elementwise form it replaced (docs/performance.md)
    factor = torch.zeros(m, count, n, dtype=z.dtype)
    chosen = torch.zeros(m, count, dtype=torch.long)
    rows = torch.arange(m)
    for i in range(count):
        pick = residual.argmax(-1)
        chosen[:, i] = pick
        col = se_cross_kernel(zs, sq, zs[rows, pick][:, None], sq[rows, pick][:, None],
                              outputscale)[..., 0]  # m x N
        if i:
            col = col - (factor[rows, :i, pick][:, None, :] @ factor[:, :i])[:, 0]
        col = col / residual[rows, pick].clamp_min(1e-300).sqrt()[:, None]
        factor[:, i] = col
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


def _sq_dist_grad(w: Tensor, a: Tensor, b: Tensor) -> Tensor:
    """``sum_ij w_ij (a_id - b_jd)^2`` per problem and dimension, `b x D`, from
    ``w`` `b x A x B` and scaled inputs ``a`` `b x A x D`, ``b`` `b x B x D`: a kernel
    block's share of the gradient in the log length-scales, with ``w`` the bound's
    derivative in each kernel entry times the entry. By the expansion
    ``|a|^2 + |b|^2 - 2 a.b`` (two reductions and one product, never `b x A x B x D`)."""
    return ((a * a) * w.sum(-1)[..., None]).sum(-2) + ((b * b) * w.sum(-2)[..., None]).sum(-2) \
        - 2.0 * (a * (w @ b)).sum(-2)


#: rows of a batch evaluated together by ``titsias_bound_and_grad``: their `M x N`
#: buffers kept under this many bytes. Larger buffers come from fresh memory maps
#: (glibc maps anything over 32 MB anew), and touching each new page cost as much as
#: the products: 30 % off an evaluation at N = 1500, M = 256 (docs/performance.md)
CHUNK_BYTES = 8 * 2**20


@torch.no_grad()
def titsias_bound_and_grad(z: Tensor, y: Tensor, inducing: Tensor,
                           log_params: Tensor) -> tuple[Tensor, Tensor]:
    """``titsias_bound`` and its gradient in ``log_params``, by hand.

    In ``A = K_ZZ + P / s2`` form, ``F = c0 - n/2 log s2 - 1/2 log|A| + 1/2 log|K_ZZ|
    - y'y/(2 s2) + v'A^-1 v/(2 s2^2) - n sf2/(2 s2) + tr(K_ZZ^-1 P)/(2 s2)`` with
    ``v = K_ZX y``; its matrix derivatives (``w = A^-1 v``):
    ``dF/dP = K_ZZ^-1/(2 s2) + G/s2``, ``dF/dK_ZZ = K_ZZ^-1/2 - K_ZZ^-1 P K_ZZ^-1/(2 s2)
    + G``, ``dF/dv = w/s2^2``, ``G = dF/dA = -A^-1/2 - w w'/(2 s2^2)``; then
    ``dF/dK_ZX = 2 dF/dP K_ZX + dF/dv y'``, and a kernel entry's derivative is itself in
    ``log sf2`` and itself times the squared scaled difference in ``log l_d``.
    Why by hand: autograd's backward of the bound took twice its forward through its
    triangular solves and products; here the data enter through three `M x N x M`
    products (``phi``, ``S`` and ``X_P phi``), the rest is `M x M` or elementwise: about
    4x faster than autograd (``docs/performance.md``).

    Returns:
        ``(F, dF/dlog_params)``: `b` and `b x (D+2)`; NaN where a factor does not exist.
    """
    chunk = max(1, CHUNK_BYTES // (8 * inducing.shape[1] * len(z)))
    return in_row_chunks(lambda y_, i_, p_: _bound_and_grad(z, y_, i_, p_), chunk,
                         y, inducing, log_params)


def _kernels(z: Tensor, inducing: Tensor, log_params: Tensor) -> tuple[Tensor, ...]:
    """The bound's kernel matrices and ``K_ZZ``'s factor, for ``_bound_and_grad``:
    ``(zi, zs, K_ZX, K_ZZ, L^-1, info, jitter)``."""
    d = z.shape[-1]
    e = log_params.exp()
    zs, _, sq = centre(z[None] / e[:, None, :d])
    rows = torch.arange(len(log_params))[:, None]
    zi, si = zs[rows, inducing], sq[rows, inducing]
    # b x M x N, in place (no autograd here)
    k_zx = se_cross_kernel_log(zi, zs.transpose(-1, -2), sq[:, None, :],
                               log_params[:, d, None, None])
    k_zz = se_kernel(zi, si, e[:, d])
    chol, info, jitter = _chol_kzz(k_zz, e[:, d])
    # L^-1 explicitly (an M x M solve), then matrix products: a triangular solve
    # against the M x N right-hand side copied it in and out of LAPACK's layout, three
    # such copies cost as much as the products. L^-1's rounding grows with cond(L) =
    # cond(K_ZZ)^(1/2), at most about 1e5 with the smallest jitter
    eye = torch.eye(inducing.shape[1], dtype=z.dtype)
    l_inv = torch.linalg.solve_triangular(chol, eye.expand_as(chol), upper=False)
    return zi, zs, k_zx, k_zz, l_inv, info, jitter


def _bound_and_grad(z: Tensor, y: Tensor, inducing: Tensor,
                    log_params: Tensor) -> tuple[Tensor, Tensor]:
    n, d = z.shape
    sf2, sn2 = log_params[:, d].exp(), log_params[:, d + 1].exp()
    r2 = sn2[:, None, None]
    zi, zs, k_zx, k_zz, l_inv, info, jitter = _kernels(z, inducing, log_params)
    eye = torch.eye(inducing.shape[1], dtype=z.dtype)
    # phi = L^-1 K_ZX, not P = K_ZX K_XZ first: P squares K_ZZ's condition number
    phi = l_inv @ k_zx
    s = phi @ phi.transpose(-1, -2)  # L^-1 P L^-T
    chol_b, info_b = torch.linalg.cholesky_ex(eye + s / r2)
    b_inv = torch.cholesky_inverse(chol_b)
    c = torch.linalg.solve_triangular(chol_b, phi @ y[..., None], upper=False)
    u = torch.linalg.solve_triangular(chol_b.transpose(-1, -2), c, upper=True)  # L' w
    w = (l_inv.transpose(-1, -2) @ u)[..., 0]
    c, u, v = c[..., 0], u[..., 0], (k_zx @ y[..., None])[..., 0]
    tr_s, yy, vw = s.diagonal(dim1=-2, dim2=-1).sum(-1), (y * y).sum(-1), (v * w).sum(-1)
    bound = (-0.5 * n * math.log(2 * math.pi) - 0.5 * n * sn2.log()
             - chol_b.diagonal(dim1=-2, dim2=-1).log().sum(-1)
             - 0.5 * yy / sn2 + 0.5 * (c * c).sum(-1) / sn2**2 - 0.5 * (n * sf2 - tr_s) / sn2)
    # the matrix derivatives as L^-T X L^-1 (A^-1 = L^-T B^-1 L^-1, w w' = L^-T u u' L^-1)
    uu = u[:, :, None] * u[:, None, :]
    x_p = (eye - b_inv) / (2 * r2) - uu / (2 * r2**3)
    x_zz = 0.5 * (eye - s / r2 - b_inv) - uu / (2 * r2**2)
    lt = l_inv.transpose(-1, -2)
    # dF/dK_ZX = 2 L^-T X_P phi + dF/dv y', times K_ZX
    w_zx = torch.baddbmm((w / sn2[:, None] ** 2)[:, :, None] * y[:, None, :],
                         lt @ x_p, phi, alpha=2.0).mul_(k_zx)
    g_zz = lt @ x_zz @ l_inv
    w_zz = g_zz * k_zz
    grad = torch.empty_like(log_params)
    grad[:, :d] = _sq_dist_grad(w_zx, zi, zs) + _sq_dist_grad(w_zz, zi, zi)
    grad[:, d] = (w_zx.sum((-1, -2)) + w_zz.sum((-1, -2))
                  + jitter * g_zz.diagonal(dim1=-2, dim2=-1).sum(-1) - 0.5 * n * sf2 / sn2)
    # log s2 at fixed P, K_ZZ and v, with tr(G dA/ds2) = -tr(G P)/s2^2 and
    # tr(G P) = -tr(B^-1 S)/2 - u'Su/(2 s2^2)
    su = (s @ u[..., None])[..., 0]
    tr_gp = -0.5 * (b_inv * s).sum((-1, -2)) - 0.5 * (u * su).sum(-1) / sn2**2
    grad[:, d + 1] = -0.5 * n + (0.5 * (yy + n * sf2 - tr_s) - vw / sn2 - tr_gp) / sn2
    ok = (info == 0) & (info_b == 0)
    nan = torch.full_like(bound, float("nan"))
    return torch.where(ok, bound, nan), torch.where(ok[:, None], grad, nan[:, None])


class SparseFit(NamedTuple):
    """The sparse GP's fitted state: its hyperparameters and each output's inducing set
    (indices into the training data, `m x M`; ``None``: choose them for these
    hyperparameters, as for the fixed initial values)."""

    hyper: Hyper
    inducing: Tensor | None = None


class SparseGPModel(ExactGPModel):
    """Independent sparse GPs (SGPR), one per GP-state dimension; see the module docstring.

    While ``N <= M`` every training input is inducing and the model *is* the exact GP: its
    fit (eq. 3) and its predictor, the same numbers bit for bit.

    Args:
        n_inducing: ``M``, inducing inputs per output.
        Others as ``ExactGPModel`` (``fitter`` must be ``batched``; past ``N = M``
            ``fit_starts`` counts the initial and the previous values only).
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

    def _start_states(self, m: int, d: int) -> tuple[SparseFit, SparseFit | None]:
        initial, previous = super()._start_states(m, d)
        return SparseFit(initial), None if previous is None else SparseFit(previous,
                                                                            self.inducing)

    def _fit_batched(self, z: Tensor, ys: Tensor, initial: SparseFit,
                     previous: SparseFit | None) -> tuple[SparseFit, FitOutcome]:
        m = ys.shape[0]
        if len(z) <= self.n_inducing:
            # every input inducing: the bound is eq. 3 (its trace term vanishes), so the
            # exact GP's fit, whose closed-form gradient costs a few N^3 per evaluation
            # against the bound's dozen (docs/performance.md)
            hyper, outcome = super()._fit_batched(
                z, ys, initial.hyper, None if previous is None else previous.hyper)
            outcome.extra["n_inducing"] = len(z)
            return SparseFit(hyper, torch.arange(len(z)).expand(m, -1).clone()), outcome
        select = (previous if previous is not None else initial).hyper
        inducing = greedy_inducing(z, *select[:2], self.n_inducing)
        # labelled as the exact GP's best_start: 0 the initial values, 1 the previous fit
        labels, starts = [0], [initial.hyper]
        if previous is not None:
            warm_only = self.fit_warm_above is not None and len(z) > self.fit_warm_above
            labels, starts = ([1], [previous.hyper]) if warm_only or self.fit_starts < 2 \
                else ([0, 1], [initial.hyper, previous.hyper])
        res = maximise(lambda out, theta: titsias_bound_and_grad(z, ys[out], inducing[out],
                                                                 theta),
                       torch.stack([self._packed(h) for h in starts], 1),
                       self._packed_bounds(z.shape[-1]), n=len(z), maxiter=self.fit_maxiter)
        return SparseFit(res.hyper, inducing), self._outcome(res, labels,
                                                             n_inducing=inducing.shape[1])

    def _set_hyperparameters(self, state: SparseFit) -> None:
        hyper, inducing = state
        f, u, _ = self._data
        n, m = len(f), len(hyper[1])
        if n <= self.n_inducing:  # every input inducing: the exact GP's predictor
            super()._set_hyperparameters(hyper)
            self.inducing = torch.arange(n).expand(m, -1).clone()
            return
        z = self.input_transform(torch.cat([f, u], -1))
        if inducing is None or inducing.shape[0] != m or int(inducing.max()) >= n:
            inducing = greedy_inducing(z, hyper[0], hyper[1], self.n_inducing)
        y = self.gp_targets()
        self.inducing = inducing
        self.lengthscale, self.outputscale, self.noise = hyper
        self.predictor = sparse_predictor(
            torch.cat([f, u], -1), y, inducing,
            self.input_transform.full_lengthscale(self.lengthscale), self.outputscale,
            self.noise, input_scale=self.input_transform.scale,
            output_scale=self.outcome_transform.scale,
            bound=titsias_bound(z, y, inducing, torch.cat(
                [self.lengthscale, self.outputscale[:, None], self.noise[:, None]],
                -1).log()).detach())

    def condition(self, f: Tensor, u: Tensor, f_next: Tensor) -> SparseGPModel:
        """``DynamicsModel.condition``: the optimal variational posterior on all the data,
        the hyperparameters and inducing inputs held (while every input is inducing, the
        exact GP's block update)."""
        self._require_fit("condition")
        if self.n_train + len(f) <= self.n_inducing:
            new = super().condition(f, u, f_next)
            new.inducing = torch.arange(new.n_train).expand(len(self.outputscale), -1).clone()
            return new
        new = copy.copy(self)
        new._data = tuple(torch.cat([a, b.to(a.dtype)]) for a, b in
                          zip(self._data, (f, u, f_next), strict=True))
        new._set_hyperparameters(SparseFit((self.lengthscale, self.outputscale, self.noise),
                                           self.inducing))
        return new

    def state(self) -> dict[str, Any]:
        out = super().state()
        out["config"].update(n_inducing=self.n_inducing)
        out["inducing"] = self.inducing
        return out

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> SparseGPModel:
        model = cls(**state["config"])
        data, hp = state["data"], state["hyperparameters"]
        model._data = (data["f"], data["u"], data["f_next"])
        model.outcome_transform = RmsOutcomeTransform(hp["y_scale"])
        model._set_hyperparameters(SparseFit((hp["lengthscale"], hp["outputscale"],
                                              hp["noise"]), state["inducing"]))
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

