"""The Rust units against plain PyTorch references (written here), gradcheck in float64, and
the HP KL against torch.distributions."""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F
from torch.distributions import Normal, kl_divergence

from saac import _core
from saac.nn import (
    BernoulliDropout,
    CReLU,
    DropoutActivation,
    HierarchicalPriorActivation,
    NoisyLinear,
    StochasticActivation,
    sigma_from,
)

D = torch.float64


def ref_sa(h, layer, eps, mode):
    wx, bx, wm, bm = layer.split_parameters()
    x, mu = F.linear(h, wx, bx), F.linear(h, wm, bm)
    if mode == "half":
        pre = torch.cat([x, mu + layer.sigma * eps], -1)
    elif mode == "full":
        pre = torch.cat([x, mu], -1) + layer.sigma * eps
    else:
        pre = torch.cat([x, mu], -1)
    return F.leaky_relu(pre)


@pytest.mark.parametrize("mode", ["half", "full", "none"])
def test_sa_matches_reference_and_gradchecks(mode):
    torch.manual_seed(0)
    layer = StochasticActivation(6, 8, stochastic=mode, sigma=0.3).to(D)
    h = torch.randn(5, 6, dtype=D, requires_grad=True)
    out = layer(h)
    eps = layer.last_eps
    assert (eps is None) == (mode == "none")
    torch.testing.assert_close(out, ref_sa(h, layer, eps, mode), rtol=1e-6, atol=1e-6)
    replay = layer(h, eps=eps) if eps is not None else layer(h)
    torch.testing.assert_close(replay, out, rtol=0, atol=0)
    params = (h, layer.linear.weight, layer.linear.bias)

    def sa_leaky_relu(h, w, b):
        return _core.stochastic_activation(h, w, b, 4, 0.3, mode, "leaky_relu", eps)[0]

    def sa_tanh(h, w, b):
        return _core.stochastic_activation(h, w, b, 4, 0.3, mode, "tanh", eps)[0]

    assert torch.autograd.gradcheck(sa_leaky_relu, params)
    assert torch.autograd.gradcheck(sa_tanh, params)


def test_sa_noise_comes_from_torch_generator_and_has_its_own_switch():
    layer = StochasticActivation(4, 6, sigma=1.0)
    h = torch.randn(3, 4)
    torch.manual_seed(7)
    a = layer(h)
    torch.manual_seed(7)
    b = layer(h)
    torch.testing.assert_close(a, b)
    c = layer(h)
    assert not torch.equal(a, c)
    layer.eval()
    assert not torch.equal(layer(h), layer(h)), "eval() must not silence the noise"
    layer.noise_enabled = False
    torch.testing.assert_close(layer(h), layer(h, deterministic=True))
    torch.testing.assert_close(layer(h, deterministic=True), F.leaky_relu(layer.mean(h)))
    wx, bx, wm, bm = layer.split_parameters()
    torch.testing.assert_close(layer.mean(h), torch.cat([F.linear(h, wx, bx), F.linear(h, wm, bm)], -1))


def test_sa_multi_sample_path_shares_the_trunk():
    layer = StochasticActivation(4, 6, sigma=0.5)
    h = torch.randn(3, 4)
    many = layer(h, n_samples=50)
    assert many.shape == (50, 3, 6)
    eps = layer.last_eps
    assert eps.shape == (50, 3, 3)
    torch.testing.assert_close(many[7], layer(h, eps=eps[7]))
    # the deterministic half is the same in every sample
    torch.testing.assert_close(many[:, :, :3], many[:1, :, :3].expand(50, 3, 3))


def test_sa_bad_settings_name_the_parameter():
    with pytest.raises(ValueError, match="sigma"):
        StochasticActivation(4, 6, sigma=0.0)
    with pytest.raises(ValueError, match="sigma"):
        StochasticActivation(4, 6, sigma=-1.0)
    with pytest.raises(ValueError, match="stochastic"):
        StochasticActivation(4, 6, stochastic="quarter")
    with pytest.raises(ValueError, match="n_samples"):
        StochasticActivation(4, 6)(torch.zeros(1, 4), n_samples=0)
    with pytest.raises(ValueError, match="eps"):
        StochasticActivation(4, 6)(torch.zeros(2, 4), eps=torch.zeros(5, 5))
    with pytest.raises(TypeError, match="h"):
        _core.stochastic_activation([0.0], torch.zeros(2, 1), torch.zeros(2), 1, 0.1, "half")
    with pytest.raises(ValueError, match="z_features"):
        _core.stochastic_activation(torch.zeros(1, 1), torch.zeros(2, 1), torch.zeros(2), 2, 0.1, "half")
    assert math.isclose(sigma_from(neg_log_var=6.0), math.exp(-3.0))
    assert math.isclose(sigma_from(), math.exp(-3.0))


def hp_kl(layer, crelu, eps):
    """The Rust HP unit's KL as a function of the inputs gradcheck varies: h, z_prev and the
    logvar and prior weights (the rest of ``layer``, ``crelu`` and ``eps`` held fixed)."""

    def kl(h, zp, wl, wp):
        weights = (layer.x.weight, layer.x.bias, layer.mu.weight, layer.mu.bias, wl, layer.logvar.bias, wp, layer.prior.bias)
        return _core.hierarchical_prior(h, weights, zp, layer.prior_logvar, (-50.0, 50.0), crelu, "tanh", eps)[2]

    return kl


def test_hp_matches_reference_kl_and_gradchecks():
    torch.manual_seed(1)
    for crelu in (False, True):
        layer = HierarchicalPriorActivation(6, 8, neg_log_var=4.0, crelu_prior=crelu).to(D)
        h = torch.randn(5, 6, dtype=D, requires_grad=True)
        z_prev = torch.randn(5, 4, dtype=D, requires_grad=True)
        out, z, kl = layer(h, z_prev)
        eps = layer.last_eps
        x = F.linear(h, layer.x.weight, layer.x.bias)
        mu = F.linear(h, layer.mu.weight, layer.mu.bias)
        logvar = F.linear(h, layer.logvar.weight, layer.logvar.bias).clamp(*layer.logvar_range)
        want_z = mu + torch.exp(0.5 * logvar) * eps
        prior_in = torch.cat([F.relu(z_prev), F.relu(-z_prev)], -1) if crelu else z_prev
        mu_p = F.linear(prior_in, layer.prior.weight, layer.prior.bias)
        torch.testing.assert_close(z, want_z, rtol=1e-6, atol=1e-6)
        torch.testing.assert_close(out, F.leaky_relu(torch.cat([x, want_z], -1)), rtol=1e-6, atol=1e-6)
        q = Normal(mu, torch.exp(0.5 * logvar))
        p = Normal(mu_p, torch.full_like(mu_p, math.exp(0.5 * layer.prior_logvar)))
        torch.testing.assert_close(kl, kl_divergence(q, p).sum(-1), rtol=1e-6, atol=1e-6)
        assert torch.autograd.gradcheck(hp_kl(layer, crelu, eps), (h, z_prev, layer.logvar.weight, layer.prior.weight))


def test_hp_prior_reads_the_previous_sample():
    layer = HierarchicalPriorActivation(3, 4)
    h = torch.randn(2, 3)
    _, _, kl_a = layer(h, torch.zeros(2, 2), eps=torch.zeros(2, 2))
    _, _, kl_b = layer(h, torch.ones(2, 2), eps=torch.zeros(2, 2))
    assert not torch.allclose(kl_a, kl_b)


@pytest.mark.parametrize("factorised", [False, True])
def test_noisy_linear_matches_reference_gradchecks_and_uses_mean_at_test(factorised):
    torch.manual_seed(2)
    layer = NoisyLinear(5, 3, factorised=factorised).to(D)
    x = torch.randn(4, 5, dtype=D, requires_grad=True)
    want = F.linear(x, layer.mu_w + layer.sigma_w * layer.eps_w, layer.mu_b + layer.sigma_b * layer.eps_b)
    torch.testing.assert_close(layer(x), want, rtol=1e-6, atol=1e-6)
    if factorised:
        assert torch.linalg.matrix_rank(layer.eps_w, atol=1e-5) == 1  # outer product
        assert layer.sigma_w[0, 0].item() == pytest.approx(0.5 / math.sqrt(5))
    else:
        assert layer.sigma_w[0, 0].item() == pytest.approx(0.017)
    before = layer(x)
    torch.testing.assert_close(layer(x), before)  # noise fixed until reset
    layer.reset_noise()
    assert not torch.allclose(layer(x), before)
    layer.noise_enabled = False
    torch.testing.assert_close(layer(x), F.linear(x, layer.mu_w, layer.mu_b))

    def noisy(x, mw, sw, mb, sb):
        return _core.noisy_linear(x, mw, sw, mb, sb, layer.eps_w, layer.eps_b)

    assert torch.autograd.gradcheck(noisy, (x, layer.mu_w, layer.sigma_w, layer.mu_b, layer.sigma_b))


def _signed_sqrt(e: torch.Tensor) -> torch.Tensor:
    """f(e) = sgn(e) sqrt|e| as the unit computes it: IEEE's correctly rounded square root for
    float32 / float64 (Python's math.sqrt in float64, then one rounding, exact for float32's sqrt),
    torch's ops for the other dtypes. torch's own sqrt kernel is not correctly rounded on every CPU
    (an ulp off on some AVX2 machines), so it cannot be the reference for the first two."""
    if e.dtype not in (torch.float32, torch.float64):
        return e.sign() * e.abs().sqrt()
    return torch.tensor([math.copysign(math.sqrt(abs(x)), x) for x in e.double().tolist()], dtype=torch.float64).to(e.dtype)


@pytest.mark.parametrize("factorised", [False, True])
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64, torch.bfloat16])
def test_noisy_noise_in_place_is_the_documented_draw_and_moves_the_version(factorised, dtype):
    layer = NoisyLinear(37, 5, factorised=factorised).to(dtype)
    w_ptr, version = layer.eps_w.data_ptr(), layer.eps_w._version
    torch.manual_seed(3)
    layer.reset_noise()
    torch.manual_seed(3)
    if factorised:  # e_in drawn first, then e_out; f(e) = sgn(e) sqrt|e|; eps_w = f(e_out) f(e_in)^T
        e_in, e_out = (_signed_sqrt(torch.randn(n, dtype=dtype)) for n in (37, 5))
        want_w, want_b = torch.outer(e_out, e_in), e_out
    else:
        want_w, want_b = torch.randn(5, 37, dtype=dtype), torch.randn(5, dtype=dtype)
    assert torch.equal(layer.eps_w, want_w) and torch.equal(layer.eps_b, want_b)
    assert layer.eps_w.data_ptr() == w_ptr and layer.eps_w._version > version  # written in place, autograd sees it
    torch.manual_seed(3)
    w, b = _core.noisy_noise(5, 37, factorised, layer.mu_w)
    assert torch.equal(w, want_w) and torch.equal(b, want_b)


def test_noisy_noise_in_place_refuses_what_it_cannot_fill():
    with pytest.raises(ValueError, match="eps_w"):
        _core.noisy_noise_(torch.zeros(3), torch.zeros(3), True)
    with pytest.raises(ValueError, match=r"eps_b.*shape"):
        _core.noisy_noise_(torch.zeros(3, 4), torch.zeros(4), True)
    with pytest.raises(ValueError, match=r"eps_b.*dtype"):
        _core.noisy_noise_(torch.zeros(3, 4), torch.zeros(3, dtype=torch.float64), False)
    with pytest.raises(ValueError, match=r"eps_w.*floating-point"):
        _core.noisy_noise_(torch.zeros(3, 4, dtype=torch.int64), torch.zeros(3, dtype=torch.int64), True)
    with pytest.raises(TypeError, match="eps_b"):
        _core.noisy_noise_(torch.zeros(3, 4), [0.0, 0.0, 0.0], True)
    # a draw between forward and backward: autograd refuses, not a silent wrong gradient
    x = torch.randn(2, 4, requires_grad=True)
    layer = NoisyLinear(4, 3, factorised=True)
    y = layer(x).sum()
    layer.reset_noise()
    with pytest.raises(RuntimeError, match="modified by an inplace operation"):
        y.backward()


def test_crelu_and_dropout_units():
    x = torch.randn(4, 3, dtype=D, requires_grad=True)
    torch.testing.assert_close(CReLU()(x), torch.cat([F.relu(x), F.relu(-x)], -1))
    assert torch.autograd.gradcheck(_core.crelu, (x + 0.01,))
    drop = BernoulliDropout(0.3)
    y = drop(x)
    m = drop.last_mask
    torch.testing.assert_close(y, x * m / 0.7)
    torch.testing.assert_close(drop(x, mask=m), y)
    assert torch.autograd.gradcheck(lambda x: _core.bernoulli_dropout(x, 0.3, m)[0], (x,))
    drop.noise_enabled = False
    assert drop(x) is x
    with pytest.raises(ValueError, match="p"):
        BernoulliDropout(1.0)


@pytest.mark.parametrize("activation", ["leaky_relu", "crelu"])
def test_dropout_activation_matches_reference_replays_and_gradchecks(activation):
    torch.manual_seed(0)
    layer = DropoutActivation(6, 8, p=0.25, activation=activation).to(D)
    h = torch.randn(50, 6, dtype=D, requires_grad=True)
    pre = F.linear(h, layer.linear.weight, layer.linear.bias)
    y = F.leaky_relu(pre) if activation == "leaky_relu" else torch.cat([F.relu(pre), F.relu(-pre)], -1)
    out = layer(h)
    m = layer.last_eps
    assert m is not None and m.shape == y.shape == (50, layer.out_features) and layer.noise_features == layer.out_features
    assert set(m.unique().tolist()) == {0.0, 1.0}  # some units dropped, some kept
    torch.testing.assert_close(out, y * m / 0.75)
    torch.testing.assert_close(layer(h, eps=m), out, rtol=0, atol=0)  # the stored mask replays exactly
    # MAP is the expectation over masks: no mask, E[y m / (1 - p)] = y
    torch.testing.assert_close(layer(h, deterministic=True), y)
    assert layer.last_eps is None
    many = layer(h[:2], n_samples=4000)
    torch.testing.assert_close(many.mean(0), y[:2], atol=0.05 * float(y[:2].abs().max()) + 1e-3, rtol=0)
    layer.noise_enabled = False
    torch.testing.assert_close(layer(h), y)
    layer.noise_enabled = True

    def masked(h, w, b):
        a = _core.stochastic_activation(h, w, b, 4, 1.0, "none", activation, None, None)[0]
        return _core.bernoulli_dropout(a, 0.25, m)[0]

    assert torch.autograd.gradcheck(masked, (h[:, :] + 0.01, layer.linear.weight, layer.linear.bias))
    with pytest.raises(ValueError, match="dropout rate"):
        DropoutActivation(6, 8, p=1.0)
