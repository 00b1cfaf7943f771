"""Stochastic weights are stochastic activations with an input-dependent variance (the local
reparameterisation trick; docs/stochastic-weights.md): for Gaussian weights
``W ~ N(M, S)`` elementwise, ``z = W h ~ N(M h, diag(S (h * h)))``. Samples of ``z`` from such a
layer and from saac's activation layers given that variance agree in mean and covariance within
sampling error."""

from __future__ import annotations

import math

import torch

from saac.nn import HierarchicalPriorActivation, StochasticActivation

N = 100_000  # samples per side: sampling errors of ~0.5% of a standard deviation
IN, OUT = 6, 4


def moments(z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    return z.mean(0), torch.cov(z.T)


def assert_same_gaussian(a: torch.Tensor, b: torch.Tensor, var: torch.Tensor) -> None:
    """Mean and covariance of ``a`` and ``b`` agree within 5 standard errors of their difference."""
    (mean_a, cov_a), (mean_b, cov_b) = moments(a), moments(b)
    sd = var.sqrt()
    assert torch.all((mean_a - mean_b).abs() < 5 * sd * math.sqrt(2 / N)), (mean_a, mean_b)
    # SE of a sample covariance entry with independent units: sd_i sd_k sqrt((1 + [i == k]) / N)
    scale = torch.outer(sd, sd) * torch.sqrt((1 + torch.eye(len(sd), dtype=sd.dtype)) / N)
    assert torch.all((cov_a - cov_b).abs() < 5 * math.sqrt(2) * scale), (cov_a, cov_b)
    assert torch.allclose(torch.diag(cov_a), var, rtol=0.05)  # both have the variance S (h * h)


H = 3  # inputs: the variance S (h * h) differs from one to the next


def test_gaussian_weights_match_the_activation_layer_with_their_input_dependent_variance():
    gen = torch.Generator().manual_seed(0)
    hs = torch.randn(H, IN, generator=gen, dtype=torch.float64)
    m = torch.randn(OUT, IN, generator=gen, dtype=torch.float64)
    s = torch.rand(OUT, IN, generator=gen, dtype=torch.float64) * 0.5 + 0.05  # weight variances S
    var = (hs * hs) @ s.T  # (H, OUT): the local reparameterisation, Var[z | h] = S (h * h), Cov = 0 off the diagonal
    ratio = var.max(0).values / var.min(0).values  # each unit's variance moves with h, beyond sampling error
    assert float(ratio.min()) > 1.1 and float(ratio.max()) > 2.0
    assert -12 < float(var.log().min()) and float(var.log().max()) < 2  # inside HPA3C's log-variance clamp
    # HPA3C's log sigma_t^2(h) = W_v h + b_v is linear in h: through H <= IN + 1 points it can be exact
    design = torch.cat([hs, torch.ones(H, 1, dtype=torch.float64)], 1)  # (H, IN + 1)
    coef = torch.linalg.lstsq(design, var.log()).solution  # (IN + 1, OUT)
    torch.testing.assert_close(design @ coef, var.log(), rtol=0.0, atol=1e-10)
    layer = HierarchicalPriorActivation(IN, 2 * OUT).double()  # z has OUT units
    with torch.no_grad():  # mu(h) = M h, log sigma_t^2(h) = log(S (h * h)) at each of the H inputs
        layer.mu.weight.copy_(m)
        layer.mu.bias.zero_()
        layer.logvar.weight.copy_(coef[:IN].T)
        layer.logvar.bias.copy_(coef[IN])
    torch.manual_seed(1)
    for j, h in enumerate(hs):
        w = m + s.sqrt() * torch.randn(N, OUT, IN, generator=gen, dtype=torch.float64)
        z_weights = torch.einsum("noi,i->no", w, h)  # a fresh weight sample per draw
        _, z_activations, _ = layer(h.expand(N, IN), torch.zeros(N, OUT, dtype=torch.float64))
        assert_same_gaussian(z_weights, z_activations, var[j])
        sd = float(var[j].sqrt().max())
        assert torch.allclose(z_activations.mean(0), m @ h, atol=5 * sd / math.sqrt(N))  # the mean M h, from the weights


def test_a_gaussian_bias_is_sa3c_fixed_variance_layer():
    # SA3C's fixed sigma is the weight-noise picture with S = 0 and a Gaussian bias b ~ N(b_mu, sigma^2)
    sigma = math.exp(-2.0 / 2)  # neg_log_var s = 2
    layer = StochasticActivation(IN, 2 * OUT, "half", neg_log_var=2.0, activation="identity").double()
    gen = torch.Generator().manual_seed(2)
    # the layer's stacked weights set by hand: rows [W_x; W_mu], the output cat[x, z]
    weight = torch.randn(layer.x_features + OUT, IN, generator=gen, dtype=torch.float64)
    bias = torch.randn(layer.x_features + OUT, generator=gen, dtype=torch.float64)
    with torch.no_grad():
        layer.linear.weight.copy_(weight)
        layer.linear.bias.copy_(bias)
    w_mu, b_mu = weight[layer.x_features :], bias[layer.x_features :]
    torch.manual_seed(3)
    for h in torch.randn(H, IN, generator=gen, dtype=torch.float64):
        z_bias = w_mu @ h + b_mu + sigma * torch.randn(N, OUT, generator=gen, dtype=torch.float64)
        out = layer(h.expand(N, IN)).detach()
        z_sa = out[:, layer.x_features :]  # cat[x, z]: z is the second half
        x = weight[: layer.x_features] @ h + bias[: layer.x_features]  # the deterministic half, from the weights
        torch.testing.assert_close(out[:, : layer.x_features], x.expand(N, -1), rtol=1e-12, atol=1e-12)
        assert_same_gaussian(z_bias, z_sa, torch.full((OUT,), sigma**2, dtype=torch.float64))
