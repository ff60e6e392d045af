"""Eq. 2's SE-ARD kernel in its two forms, against the kernel written out by hand."""

from __future__ import annotations

import pytest
import torch
from tolerances import reordered_sum, ulps

from glx.models.kernels import centre, se_cross_kernel_log, se_kernel, se_train_kernel

D = torch.float64


def _by_hand(a, b, lengthscale, outputscale):
    """``sf2 exp(-1/2 sum_d ((a_d - b_d) / l_d)^2)`` from differences, `b x Na x Nb`."""
    d = (a[None, :, None, :] - b[None, None, :, :]) / lengthscale[:, None, None, :]
    return outputscale[:, None, None] * torch.exp(-0.5 * (d**2).sum(-1))


def _expansion_rtol(zs) -> float:
    """The kernel through ``|a|^2 + |b|^2 - 2 a.b`` against differences: the squared
    distance's error is a few roundings of ``|a|^2 + |b|^2`` (at most twice the largest
    squared norm of the centred scaled inputs), and it passes to ``k`` as a relative
    error of half of it; a margin of 4 for the dot product's terms."""
    return ulps(2 * float((zs**2).sum(-1).max()), 4 * zs.shape[-1])


def _problem(n=30, d=4, b=3, seed=0):
    gen = torch.Generator().manual_seed(seed)
    z = torch.rand(n, d, generator=gen, dtype=D) * 2 - 1
    ls = torch.rand(b, d, generator=gen, dtype=D) + 0.2
    sf2 = torch.rand(b, generator=gen, dtype=D) + 0.5
    return z, ls, sf2


def test_training_kernel_is_eq2():
    z, ls, sf2 = _problem()
    k, zs = se_train_kernel(z, ls, sf2)
    assert k.shape == (3, 30, 30) and zs.shape == (3, 30, 4)
    torch.testing.assert_close(k, _by_hand(z, z, ls, sf2), rtol=_expansion_rtol(zs), atol=0)
    # exact zeros on the diagonal's distances: k(z, z) = sf2 exactly
    assert torch.equal(k.diagonal(dim1=-2, dim2=-1), sf2[:, None].expand(3, 30))
    # the mean of 30 centred values: a sum's rounding, divided by 30
    mean_bound = reordered_sum(30, float(zs.abs().sum(1).max())) / 30 + ulps(zs.abs().max())
    torch.testing.assert_close(zs.mean(1), torch.zeros(3, 4, dtype=D), rtol=0, atol=mean_bound)


def test_autograd_and_in_place_forms_agree_bit_for_bit():
    """The fit computes K in place under no_grad; eq. 3's reference differentiates it."""
    z, ls, sf2 = _problem()
    with torch.no_grad():
        fast, _ = se_train_kernel(z, ls, sf2)
    ls_g, sf2_g = ls.clone().requires_grad_(True), sf2.clone().requires_grad_(True)
    ref, _ = se_train_kernel(z, ls_g, sf2_g)
    assert torch.equal(fast, ref.detach())
    g_ls, g_sf2 = torch.autograd.grad(ref.sum(), (ls_g, sf2_g))
    hand = _by_hand(z, z, ls_g, sf2_g)
    h_ls, h_sf2 = torch.autograd.grad(hand.sum(), (ls_g, sf2_g))
    # sums of 900 positive terms, each from a kernel entry within _expansion_rtol of the
    # other's: the relative error of the terms plus the sum's
    zs = centre(z / ls[:, None, :])[0]
    rtol = 4 * _expansion_rtol(zs) + reordered_sum(900, 1.0)
    torch.testing.assert_close(g_sf2, h_sf2, rtol=rtol, atol=0)
    torch.testing.assert_close(g_ls, h_ls, rtol=rtol, atol=0)


def test_diagonal_option_changes_only_the_diagonal():
    z, ls, sf2 = _problem()
    zs, _, sq = centre(z / ls[:, None, :])
    plain, zeroed = se_kernel(zs, sq, sf2), se_kernel(zs, sq, sf2, zero_diagonal=True)
    off = ~torch.eye(30, dtype=torch.bool)
    assert torch.equal(plain[:, off], zeroed[:, off])
    # on the diagonal the distance a rounding away from 0 (|z|^2 + |z|^2 - 2 z.z) or 0
    torch.testing.assert_close(plain, zeroed, rtol=_expansion_rtol(zs), atol=0)


@pytest.mark.parametrize("seed", [0, 1])
def test_fused_log_space_cross_kernel_is_eq2(seed):
    z, ls, sf2 = _problem(seed=seed)
    gen = torch.Generator().manual_seed(10 + seed)
    q = torch.rand(7, 4, generator=gen, dtype=D) * 2 - 1
    xs, c, x_sq = centre(z / ls[:, None, :])
    qs = q / ls[:, None, :] - c  # test inputs on the training inputs' centre
    k = se_cross_kernel_log(qs, xs.transpose(-1, -2), x_sq[:, None, :],
                            sf2.log()[:, None, None])
    assert k.shape == (3, 7, 30)
    both = torch.cat([xs, qs], dim=1)  # every centred scaled input of the two sets
    torch.testing.assert_close(k, _by_hand(q, z, ls, sf2), rtol=_expansion_rtol(both), atol=0)
