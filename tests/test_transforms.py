"""The GP's input and outcome transforms and its targets, each on its own."""

from __future__ import annotations

import math

import pytest
import torch
from tolerances import ulps

from glx.models import BoundsInputTransform, RmsOutcomeTransform, Targets

D = torch.float64


def _t(*values):
    return torch.tensor(values, dtype=D)


def test_input_transform_maps_the_bounds_to_minus_one_one():
    tf = BoundsInputTransform(_t(-2.0, 0.0, 10.0), _t(2.0, 4.0, 20.0))
    z = torch.tensor([[-2.0, 0.0, 10.0], [2.0, 4.0, 20.0], [0.0, 1.0, 17.5], [4.0, 6.0, 0.0]],
                     dtype=D)
    expected = torch.tensor([[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], [0.0, -0.5, 0.5],
                             [2.0, 2.0, -3.0]], dtype=D)  # outside the box: beyond +-1
    # (z - centre) * scale: two roundings of values up to |z| = 20 times scale 0.5
    torch.testing.assert_close(tf(z), expected, rtol=0, atol=ulps(20 * 0.5, 2))
    assert tf.kept.tolist() == [0, 1, 2]
    # 2 / (high - low): two roundings of the typed 0.5, 0.5, 0.2
    torch.testing.assert_close(tf.scale, _t(0.5, 0.5, 0.2), rtol=0, atol=ulps(0.5, 2))


def test_input_transform_drops_ignored_inputs_and_keeps_batch_shape():
    tf = BoundsInputTransform(_t(-2.0, 0.0, 10.0), _t(2.0, 4.0, 20.0), ignored=[0])
    z = _t(0.0, 1.0, 17.5).expand(2, 3, 3)
    out = tf(z)
    assert out.shape == (2, 3, 2) and tf.kept.tolist() == [1, 2]
    torch.testing.assert_close(out[0, 0], _t(-0.5, 0.5), rtol=0, atol=ulps(20 * 0.5, 2))
    # the scale stays per raw input: a predictor folds it into raw inputs
    torch.testing.assert_close(tf.scale, _t(0.5, 0.5, 0.2), rtol=0, atol=ulps(0.5, 2))
    full = tf.full_lengthscale(_t(0.3, 0.7)[None].expand(4, 2))
    assert full.shape == (4, 3)
    assert bool(torch.isinf(full[:, 0]).all())
    torch.testing.assert_close(full[:, 1:], _t(0.3, 0.7).expand(4, 2), rtol=0, atol=0)


def test_folded_scaling_gives_the_same_scaled_distances():
    """What the predictor folds in (scale / lengthscale on raw inputs, inf on dropped
    inputs) measures the same distances as the transform followed by the lengthscale."""
    low, high = _t(-2.0, 0.0, 10.0), _t(2.0, 4.0, 20.0)
    tf = BoundsInputTransform(low, high, ignored=[2])
    gen = torch.Generator().manual_seed(0)
    a, b = torch.rand(2, 5, 3, generator=gen, dtype=D) * (high - low) + low
    ls = _t(0.4, 1.3)[None]
    direct = (tf(a) - tf(b)) / ls
    folded = (a - b) * tf.scale / tf.full_lengthscale(ls)
    # the same distance by another order of four roundings (|a|, |b| <= 20, scale / ls <= 1.25)
    torch.testing.assert_close(folded[:, :2], direct, rtol=0, atol=ulps(2 * 20 * 1.25, 4))
    assert bool((folded[:, 2] == 0).all())


def test_outcome_transform_divides_by_the_rms_without_centring():
    y = torch.tensor([[3.0, 0.0, 1.0], [4.0, 0.0, -1.0]], dtype=D)  # N = 2, m = 3
    tf = RmsOutcomeTransform.fit(y)
    # sqrt((9 + 16) / 2), an all-zero output gets the floor, sqrt((1 + 1) / 2)
    # a mean of squares and a root (three roundings), against Python's own
    torch.testing.assert_close(tf.scale, _t(math.sqrt(12.5), 1e-8, 1.0), rtol=ulps(1, 3), atol=0)
    scaled = tf(y)
    torch.testing.assert_close(scaled[:, 0], _t(3.0, 4.0) / math.sqrt(12.5), rtol=ulps(1, 4),
                               atol=0)
    torch.testing.assert_close(scaled[:, 2], _t(1.0, -1.0), rtol=0, atol=0)  # mean stays 0
    assert tf(y[None]).shape == (1, 2, 3)


@pytest.mark.parametrize("target, delta_dims, mask", [
    ("next", (), [False, False, False]),
    ("next", (0,), [True, False, False]),  # a dropped invariant input: always a delta
    ("delta", (), [True, True, True]),
    ("delta", (0,), [True, True, True]),
])
def test_targets_and_their_inverse(target, delta_dims, mask):
    targets = Targets(target, 3, delta_dims=delta_dims)
    assert targets.mask.tolist() == mask
    f = torch.tensor([[1.0, 2.0, 3.0], [-1.0, 0.5, 0.0]], dtype=D)
    f_next = torch.tensor([[1.5, 1.0, 3.0], [0.0, 0.5, -2.0]], dtype=D)
    by_hand = {(0, 0): 0.5, (0, 1): -1.0, (0, 2): 0.0, (1, 0): 1.0, (1, 1): 0.0, (1, 2): -2.0}
    y = targets.to_targets(f, f_next)
    for (i, j), delta in by_hand.items():
        assert float(y[i, j]) == (delta if mask[j] else float(f_next[i, j]))
    # a prediction of the targets becomes a prediction of the next state
    # a difference and a sum of values up to 3: two roundings
    torch.testing.assert_close(targets.to_next(f, targets.to_targets(f, f_next)), f_next,
                               rtol=0, atol=ulps(3, 2))
    assert (targets.weights is None) == (not any(mask))


def test_targets_refuse_an_unknown_target():
    with pytest.raises(ValueError, match="model.target must be one of"):
        Targets("next_state", 3)
