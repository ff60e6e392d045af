"""The cart-pole against an independent integration of its Lagrangian."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.integrate import solve_ivp

from glx.systems import CartPole


def _lagrange_rhs(m1, m2, l, b, g, u):
    """EOM from the mass matrix of cart + uniform rod, solved numerically."""
    def rhs(_, s):
        _, yd, th, thd = s
        mass = np.array([[m1 + m2, 0.5 * m2 * l * np.cos(th)],
                         [0.5 * m2 * l * np.cos(th), m2 * l**2 / 3]])
        force = np.array([u - b * yd + 0.5 * m2 * l * np.sin(th) * thd**2,
                          -0.5 * m2 * g * l * np.sin(th)])
        ydd, thdd = np.linalg.solve(mass, force)
        return [yd, ydd, thd, thdd]
    return rhs


def test_step_matches_independent_integration():
    sys = CartPole()
    gen = torch.Generator().manual_seed(0)
    x = sys.sample_states(20, gen)
    u = sys.sample_actions(20, gen)
    ours = sys.step(x, u).numpy()
    for i in range(20):
        sol = solve_ivp(_lagrange_rhs(0.5, 0.5, 0.6, 0.2, 9.82, float(u[i, 0])), (0, 0.1),
                        x[i].numpy(), rtol=1e-12, atol=1e-12, method="DOP853")
        ref = sol.y[:, -1]
        np.testing.assert_allclose(ours[i], ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())


def test_energy_never_increases_without_force():
    sys = CartPole()
    x = torch.tensor([[0.0, 1.5, 2.0, -3.0], [1.0, -2.0, 0.5, 6.0]], dtype=torch.float64)
    energy = [sys.energy(x)]
    for _ in range(100):
        x = sys.step(x, torch.zeros(2, 1, dtype=torch.float64))
        energy.append(sys.energy(x))
    e = torch.stack(energy)
    assert bool((e[1:] <= e[:-1] + 1e-9).all())
    assert bool((e[-1] < e[0] - 1e-3).all())  # friction does dissipate


def test_x0_is_an_equilibrium_and_actions_are_clipped():
    sys = CartPole()
    x0 = sys.x0[None]
    assert torch.equal(sys.step(x0, torch.zeros(1, 1, dtype=torch.float64)), x0)
    big = sys.step(x0, torch.full((1, 1), 100.0, dtype=torch.float64))
    limit = sys.step(x0, torch.full((1, 1), 3.5, dtype=torch.float64))
    assert torch.equal(big, limit)


def test_coordinates():
    sys = CartPole()
    x = torch.tensor([[1.0, 2.0, 3 * math.pi / 2, 4.0]], dtype=torch.float64)
    f = sys.features(x)
    torch.testing.assert_close(f, torch.tensor([[1.0, 2.0, -1.0, 0.0, 4.0]],
                                               dtype=torch.float64))
    q = sys.to_box(x)
    assert -math.pi <= float(q[0, 2]) < math.pi
    torch.testing.assert_close(sys.features(sys.from_box(q)), f)
    assert sys.d_x == 4 and sys.d_f == 5 and sys.d_u == 1
    assert sys.dt == 0.1 and torch.equal(sys.x0, torch.zeros(4, dtype=torch.float64))


@pytest.mark.parametrize("kwargs, match", [
    ({"u_max": -1.0}, "u_min < u_max"),
    ({"dt": 0.0}, "system.dt must be a finite number > 0, got 0.0"),
    ({"grid_dims": ["nope"], "grid_bins": [3]}, "grid_dims"),
    ({"l": -1.0}, "system.l must be a finite number > 0, got -1.0"),
])
def test_bad_parameters_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CartPole(**kwargs)
