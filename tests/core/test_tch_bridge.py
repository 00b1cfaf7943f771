"""The tch bridge: torch tensors cross into the Rust core with autograd intact."""

from __future__ import annotations

import pytest
import torch

from saac import _core


def test_gaussian_activation_backprops_and_uses_torch_generator():
    mu = torch.randn(4, 8, dtype=torch.float64, requires_grad=True)
    torch.manual_seed(0)
    z1 = _core.gaussian_activation(mu, 0.1)
    torch.manual_seed(0)
    z2 = _core.gaussian_activation(mu, 0.1)
    torch.manual_seed(0)
    eps = torch.randn_like(mu)
    torch.testing.assert_close(z1, z2)
    torch.testing.assert_close(z1, mu + 0.1 * eps)
    assert z1.grad_fn is not None
    (z1 * 3).sum().backward()
    torch.testing.assert_close(mu.grad, torch.full_like(mu, 3.0))


def test_gaussian_activation_replays_given_noise_and_passes_gradcheck():
    mu = torch.randn(3, 5, dtype=torch.float64, requires_grad=True)
    eps = torch.randn(3, 5, dtype=torch.float64)
    torch.testing.assert_close(_core.gaussian_activation(mu, 0.5, eps), mu + 0.5 * eps)
    assert torch.autograd.gradcheck(lambda m: _core.gaussian_activation(m, 0.5, eps), (mu,))


def test_gaussian_activation_bad_input_raises():
    mu = torch.zeros(2, 3)
    with pytest.raises(ValueError, match="sigma"):
        _core.gaussian_activation(mu, -1.0)
    with pytest.raises(ValueError, match="eps"):
        _core.gaussian_activation(mu, 0.1, torch.zeros(3, 2))
    with pytest.raises(TypeError, match="mu"):
        _core.gaussian_activation([1.0, 2.0], 0.1)
