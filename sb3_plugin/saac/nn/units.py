"""The paper's stochastic units (section 4.1) and the NoisyNet rival, as torch modules."""

from __future__ import annotations

import math

import torch
from torch import nn

from saac import _core, validation

STOCHASTIC_MODES = ("half", "full", "none")
ACTIVATIONS = ("leaky_relu", "relu", "tanh", "identity", "crelu")


def sigma_from(sigma: float | None = None, neg_log_var: float | None = None) -> float:
    """The noise std from either ``sigma`` itself or the paper code's ``s = -log(variance)``
    (``sigma = exp(-s / 2)``; default ``s = 6``, sigma about 0.0498)."""
    if sigma is not None and neg_log_var is not None:
        raise ValueError("give sigma or neg_log_var, not both")
    if sigma is None:
        s = 6.0 if neg_log_var is None else validation.number("neg_log_var", neg_log_var)
        return math.exp(-s / 2.0)
    return validation.number("sigma", sigma, low=0.0, low_open=True)


def _glorot(layer: nn.Linear) -> nn.Linear:
    nn.init.xavier_uniform_(layer.weight)
    nn.init.zeros_(layer.bias)
    return layer


class SharedActivationLayer(nn.Module):
    """What the shared-activation layers share (the Gaussian SA units, the dropout units): one
    linear map to ``out_features`` units (``cat[x, mu]``: ``x_features`` then ``z_features``), the
    non-linearity ``activation``, the noise switch ``noise_enabled`` and the noise last used
    (``last_eps``); ``forward(h, eps=None, n_samples=None, deterministic=False)`` checks its
    arguments and samples unless ``deterministic`` or the noise is off (:meth:`activate`)."""

    def __init__(self, in_features: int, out_features: int, activation: str) -> None:
        super().__init__()
        validation.integer("out_features", out_features, low=2)
        self.activation = validation.choice("activation", activation, ACTIVATIONS)
        self.z_features = out_features // 2
        self.x_features = out_features - self.z_features
        self.linear = nn.Linear(in_features, out_features)
        self.noise_enabled = True
        self.last_eps: torch.Tensor | None = None
        self.out_features = out_features * (2 if activation == "crelu" else 1)

    def activate(self, h: torch.Tensor, eps: torch.Tensor | None, n_samples: int | None, sample: bool) -> torch.Tensor:
        """The layer's output; ``sample`` False: the MAP activation (``last_eps`` None)."""
        raise NotImplementedError

    def forward(
        self,
        h: torch.Tensor,
        eps: torch.Tensor | None = None,
        n_samples: int | None = None,
        deterministic: bool = False,
    ) -> torch.Tensor:
        validation.optional_integer("n_samples", n_samples, low=1)
        return self.activate(h, eps, n_samples, sample=not deterministic and self.noise_enabled)


class StochasticActivation(SharedActivationLayer):
    """The SA layer of SA3C (paper section 4.1, Algorithm 1).

    ``x = W_x h + b_x`` (deterministic units), ``mu = W_mu h + b_mu``,
    ``z = mu + sigma * eps`` with ``eps ~ N(0, I)``, output ``act(cat[x, z])``.
    ``stochastic="full"`` (FSA3C) adds the same noise to ``x``; ``"none"`` is the deterministic
    twin with identical shapes (``z = mu``, the A3C baseline). ``out_features`` is the width of
    ``cat[x, z]``; half of it is ``z``. ``sigma`` or ``neg_log_var`` (``s``, sigma = exp(-s/2))
    fixes the noise scale.

    ``forward(h, eps=None, n_samples=None, deterministic=False)``: ``eps`` replays noise;
    ``n_samples`` draws that many activations from one ``h`` (output ``(n, B, out)``);
    ``deterministic`` gives the MAP activation (z = mu). The noise used is kept in ``last_eps``.
    """

    def __init__(
        self,
        in_features: int,
        out_features: int = 512,
        stochastic: str = "half",
        sigma: float | None = None,
        neg_log_var: float | None = None,
        activation: str = "leaky_relu",
    ) -> None:
        self.stochastic = validation.choice("stochastic", stochastic, STOCHASTIC_MODES)
        self.sigma = sigma_from(sigma, neg_log_var)
        super().__init__(in_features, out_features, activation)
        # W_x stacked over W_mu: one GEMM gives cat[x, mu]; each block has its own Glorot init
        with torch.no_grad():
            nn.init.xavier_uniform_(self.linear.weight[: self.x_features])
            nn.init.xavier_uniform_(self.linear.weight[self.x_features :])
            nn.init.zeros_(self.linear.bias)

    @property
    def noise_features(self) -> int:
        """Width of one noise sample (``z`` for SA, ``cat[x, z]`` for FSA, 0 for none)."""
        return {"half": self.z_features, "full": self.x_features + self.z_features, "none": 0}[self.stochastic]

    def split_parameters(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Views ``(W_x, b_x, W_mu, b_mu)`` of the stacked layer."""
        w, b, dx = self.linear.weight, self.linear.bias, self.x_features
        return w[:dx], b[:dx], w[dx:], b[dx:]

    def mean(self, h: torch.Tensor) -> torch.Tensor:
        """``cat[x, mu]`` before the noise and the non-linearity."""
        return self.linear(h)

    def activate(self, h: torch.Tensor, eps: torch.Tensor | None, n_samples: int | None, sample: bool) -> torch.Tensor:
        mode = self.stochastic
        if not sample:
            mode, eps = "none", None
        out, used = _core.stochastic_activation(
            h, self.linear.weight, self.linear.bias, self.z_features, self.sigma, mode, self.activation, eps, n_samples
        )
        self.last_eps = used if mode != "none" else None
        return out

    def extra_repr(self) -> str:
        return f"stochastic={self.stochastic!r}, sigma={self.sigma:.4g}, activation={self.activation!r}"


class DropoutActivation(SharedActivationLayer):
    """The appendix's dropout stochastic units in place of the Gaussian SA layer (paper
    section 4.1 and its appendix; the appendix's own placement is not in the paper text we have:
    here the mask covers the whole shared activation).

    ``y = act(W h + b)``, output ``y * m / (1 - p)`` with ``m ~ Bernoulli(1 - p)`` elementwise;
    the policy and value heads read the same masked ``y``. The MAP activation is the
    expectation over masks, ``E[y * m / (1 - p)] = y`` (no mask). The mask plays the role of the
    Gaussian layers' ``eps``: ``forward(h, eps=mask)`` replays it, ``last_eps`` holds the one used.

    ``forward(h, eps=None, n_samples=None, deterministic=False)`` as ``StochasticActivation``'s.
    """

    stochastic = "dropout"

    def __init__(self, in_features: int, out_features: int = 512, p: float = 0.1, activation: str = "leaky_relu") -> None:
        self.p = validation.probability("p (the dropout rate)", p)
        if not self.p < 1:
            raise ValueError(f"p (the dropout rate) must be in [0, 1), got {p!r}")
        super().__init__(in_features, out_features, activation)  # no noise goes to its z_features: the mask covers all
        _glorot(self.linear)

    @property
    def noise_features(self) -> int:
        """Width of one mask (the whole activation)."""
        return self.out_features

    def activate(self, h: torch.Tensor, eps: torch.Tensor | None, n_samples: int | None, sample: bool) -> torch.Tensor:
        y, _ = _core.stochastic_activation(
            h, self.linear.weight, self.linear.bias, self.z_features, 1.0, "none", self.activation, None, n_samples
        )
        if not sample:
            self.last_eps = None
            return y
        out, self.last_eps = _core.bernoulli_dropout(y, self.p, eps)
        return out

    def extra_repr(self) -> str:
        return f"stochastic='dropout', p={self.p:.4g}, activation={self.activation!r}"


class HierarchicalPriorActivation(nn.Module):
    """The HPA3C layer (paper section 4.1): learned variance and a prior from the previous sample.

    ``log var_t = clamp(W_v h_t + b_v, *logvar_range)``, ``z_t = mu_t + exp(log var_t / 2) * eps``,
    prior ``p(z_t | z_{t-1}) = N(f_p(z_{t-1}), sigma^2)`` with ``f_p`` linear (on
    ``CReLU(z_{t-1})`` if ``crelu_prior``), and the analytic KL per sample,
    ``KL = 1/2 sum(log sigma^2 - log var_t + (var_t + (mu_t - f_p(z_{t-1}))^2) / sigma^2 - 1)``.

    ``forward(h, z_prev, eps=None, deterministic=False) -> (act(cat[x, z]), z, kl)``.
    """

    def __init__(
        self,
        in_features: int,
        out_features: int = 512,
        sigma: float | None = None,
        neg_log_var: float | None = None,
        logvar_range: tuple[float, float] = (-12.0, 2.0),
        crelu_prior: bool = False,
        activation: str = "leaky_relu",
    ) -> None:
        super().__init__()
        validation.integer("out_features", out_features, low=2)
        lo, hi = logvar_range
        if not lo < hi:
            raise ValueError(f"logvar_range must be (low, high) with low < high, got {logvar_range!r}")
        self.activation = validation.choice("activation", activation, ACTIVATIONS)
        self.prior_logvar = 2.0 * math.log(sigma_from(sigma, neg_log_var))
        self.logvar_range = (float(lo), float(hi))
        self.crelu_prior = bool(crelu_prior)
        z = out_features // 2
        self.z_features = z
        self.x = _glorot(nn.Linear(in_features, out_features - z))
        self.mu = _glorot(nn.Linear(in_features, z))
        self.logvar = _glorot(nn.Linear(in_features, z))
        self.prior = _glorot(nn.Linear(2 * z if crelu_prior else z, z))
        self.noise_enabled = True
        self.last_eps: torch.Tensor | None = None
        self.out_features = out_features * (2 if activation == "crelu" else 1)

    def forward(
        self, h: torch.Tensor, z_prev: torch.Tensor, eps: torch.Tensor | None = None, deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        if deterministic or not self.noise_enabled:
            eps = torch.zeros((*h.shape[:-1], self.z_features), dtype=h.dtype, device=h.device)
        out, z, kl, used = _core.hierarchical_prior(
            h,
            (self.x.weight, self.x.bias, self.mu.weight, self.mu.bias,
             self.logvar.weight, self.logvar.bias, self.prior.weight, self.prior.bias),
            z_prev, self.prior_logvar, self.logvar_range, self.crelu_prior, self.activation, eps,
        )  # fmt: skip
        self.last_eps = used
        return out, z, kl


class NoisyLinear(nn.Module):
    """NoisyNet's linear layer (Fortunato et al.), the paper's rival: weights
    ``w = mu_w + sigma_w * eps_w``, ``b = mu_b + sigma_b * eps_b``. Independent noise (sigma0
    0.017, ``mu ~ U[-sqrt(3/p), sqrt(3/p)]``) or factorised (sigma0 0.5 / sqrt(p),
    ``mu ~ U[-1/sqrt(p), 1/sqrt(p)]``, ``eps_w = f(e_out) f(e_in)^T``, ``f(e) = sgn(e) sqrt|e|``).

    The noise stays fixed until ``reset_noise()``; with ``noise_enabled = False`` the layer uses
    the mean weights (the NoisyNet test protocol).
    """

    eps_w: torch.Tensor  # buffers (saved with the model, not trained)
    eps_b: torch.Tensor

    def __init__(self, in_features: int, out_features: int, factorised: bool = False, sigma0: float | None = None) -> None:
        super().__init__()
        if in_features < 1 or out_features < 1:
            raise ValueError(f"in_features and out_features must be >= 1, got {in_features}, {out_features}")
        self.in_features, self.out_features, self.factorised = in_features, out_features, bool(factorised)
        sigma0 = (0.5 if factorised else 0.017) if sigma0 is None else sigma0
        if not sigma0 > 0:
            raise ValueError(f"sigma0 must be > 0, got {sigma0!r}")
        bound = 1 / math.sqrt(in_features) if factorised else math.sqrt(3 / in_features)
        sigma = sigma0 / math.sqrt(in_features) if factorised else sigma0
        self.mu_w = nn.Parameter(torch.empty(out_features, in_features).uniform_(-bound, bound))
        self.mu_b = nn.Parameter(torch.empty(out_features).uniform_(-bound, bound))
        self.sigma_w = nn.Parameter(torch.full((out_features, in_features), sigma))
        self.sigma_b = nn.Parameter(torch.full((out_features,), sigma))
        self.register_buffer("eps_w", torch.zeros(out_features, in_features))
        self.register_buffer("eps_b", torch.zeros(out_features))
        self.noise_enabled = True
        self.reset_noise()

    @torch.no_grad()
    def reset_noise(self) -> None:
        """Draw new weight noise from torch's generator."""
        _core.noisy_noise_(self.eps_w, self.eps_b, self.factorised)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.noise_enabled:
            return nn.functional.linear(x, self.mu_w, self.mu_b)
        return _core.noisy_linear(x, self.mu_w, self.sigma_w, self.mu_b, self.sigma_b, self.eps_w, self.eps_b)

    def extra_repr(self) -> str:
        return f"in={self.in_features}, out={self.out_features}, factorised={self.factorised}"


class CReLU(nn.Module):
    """Concatenated ReLU, ``cat[relu(x), relu(-x)]`` (HPA3C's option on the prior and head input)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return _core.crelu(x)


class BernoulliDropout(nn.Module):
    """Dropout as a stochastic unit (the paper's appendix variant): ``x * m / (1 - p)`` with
    ``m ~ Bernoulli(1 - p)``, active while ``noise_enabled`` (not tied to ``train()``)."""

    def __init__(self, p: float = 0.1) -> None:
        super().__init__()
        self.p = validation.number("p", p, low=0.0)
        if not self.p < 1:
            raise ValueError(f"p must be a probability in [0, 1), got {p!r}")
        self.noise_enabled = True
        self.last_mask: torch.Tensor | None = None

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        if not self.noise_enabled:
            return x
        y, self.last_mask = _core.bernoulli_dropout(x, self.p, mask)
        return y
