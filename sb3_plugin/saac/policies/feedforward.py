"""SB3 actor-critic policies whose shared layer is a stochastic activation layer (section 4.1).

The policy and value heads read the same ``act(cat[x, z])``, computed once per forward, so pi
and V see the same sample ``z``. Noise stays on while acting although SB3 puts the policy in
eval mode for rollouts; ``predict(deterministic=True)`` is MAP (``z = mu``) unless
``inference`` says otherwise (section 5.2, Table 3).
"""

from __future__ import annotations

import weakref
from typing import Any, cast

import gymnasium as gym
import torch
from stable_baselines3.common.distributions import Distribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import FlattenExtractor
from torch import nn

from saac import validation
from saac.eval.inference import INFERENCE_MODES, mean_weights, vote
from saac.nn import HierarchicalPriorActivation, NoisyLinear
from saac.noise_replay import with_auxiliary_loss
from saac.policies.distributions import unchecked
from saac.policies.layers import (
    SA_KINDS,
    SALayer,
    SharedLayer,
    default_extractor,
    mlp,
    net_arch_list,
    old_width_name,
    sa_width_of,
)
from saac.registry import Variant, Variants

POLICY_STOCHASTIC = SA_KINDS
"""The shared layers ``stochastic`` picks (:data:`saac.policies.layers.SA_KINDS`)."""


class StochasticLatent(nn.Module):
    """The shared part after the features extractor: an optional MLP trunk, then the SA layer
    ``layer`` describes (:class:`saac.policies.layers.SALayer`; ``dropout_rate`` for its dropout
    kind). Plays SB3's ``mlp_extractor`` role; ``latent_dim_pi == latent_dim_vf`` and both heads
    read the same tensor."""

    def __init__(
        self,
        features_dim: int,
        net_arch: list[int],
        activation_fn: type[nn.Module],
        layer: SALayer,
        dropout_rate: float = 0.1,
    ) -> None:
        super().__init__()
        self.trunk, width = mlp(features_dim, net_arch, activation_fn)
        self.sa: SharedLayer = layer.build(width, dropout_rate=dropout_rate)
        self.latent_dim_pi = self.latent_dim_vf = self.sa.out_features
        self.last_kl: torch.Tensor | None = None

    def latent(
        self, features: torch.Tensor, eps: torch.Tensor | None = None, n_samples: int | None = None, deterministic: bool = False
    ) -> torch.Tensor:
        h = self.trunk(features)
        if isinstance(self.sa, HierarchicalPriorActivation):
            # feed-forward HP: learned variance, KL to the prior N(f_p(0), sigma^2) (no z_{t-1} here)
            if n_samples is not None:
                h = h.unsqueeze(0).expand(n_samples, *h.shape)
            z_prev = torch.zeros((*h.shape[:-1], self.sa.z_features), dtype=h.dtype, device=h.device)
            out, _, self.last_kl = self.sa(h, z_prev, eps=eps, deterministic=deterministic)
            return out
        return self.sa(h, eps=eps, n_samples=n_samples, deterministic=deterministic)

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        z = self.latent(features)
        return z, z

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        return self.latent(features)

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        return self.latent(features)


class StochasticActPolicy(ActorCriticPolicy):
    """Actor-critic policy with the paper's shared stochastic activation layer (SA3C's layer,
    section 4.1): ``x = W_x h + b_x``, ``z = W_mu h + b_mu + sigma * eps``, heads on
    ``act(cat[x, z])``.

    :param stochastic: ``"half"`` (SA: x deterministic, z noisy), ``"full"`` (FSA: both noisy),
        ``"none"`` (the deterministic twin, same shapes, for fair baselines), ``"hp"`` (HPA3C's
        learned variance; without recurrence the prior is ``N(f_p(0), sigma^2)``) or ``"dropout"``
        (the appendix's dropout units on the shared activation, rate ``dropout_rate``; MAP is the
        expectation, no mask).
    :param dropout_rate: the dropout units' rate p (``stochastic="dropout"`` only).
    :param kl_coef: weight psi of the HP layer's KL, added to the loss (paper: 1e-5).
    :param sigma: noise std; or ``neg_log_var`` = -log(variance) as in the paper's code (default 6).
    :param sa_width: the SA layer's width, the units of ``cat[x, z]`` the heads read (default 512;
        ``latent_dim``, its old name, is accepted too).
    :param activation: non-linearity on ``cat[x, z]`` (the paper: leaky ReLU).
    :param inference: what ``predict(deterministic=True)`` does: ``"map"`` (z = mu), ``"sample"``
        (one sampled z, greedy action) or ``"vote"`` (majority over ``n_votes`` sampled z; mean
        action for Box spaces; ties broken by the mean probability).
    :param n_votes: samples for ``inference="vote"``.
    :param net_arch: hidden widths of an MLP trunk between the features extractor and the SA
        layer (default ``[64, 64]`` for vector observations, none for images).
    Other arguments are SB3's ``ActorCriticPolicy``'s; the features extractor defaults to the
    paper's conv trunk for 3x80x80 observations, ``NatureCNN`` for other images.
    """

    # SB3 types these by its own MlpExtractor and its pi/vf dict; here one shared module and one list
    mlp_extractor: StochasticLatent  # type: ignore[assignment]
    net_arch: list[int]
    latent_dim = old_width_name("latent_dim")

    def __init__(
        self,
        observation_space: gym.Space,
        action_space: gym.Space,
        lr_schedule: Any,
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        *args: Any,
        stochastic: str = "half",
        sigma: float | None = None,
        neg_log_var: float | None = None,
        sa_width: int | None = None,
        activation: str = "leaky_relu",
        inference: str = "map",
        n_votes: int = 5,
        kl_coef: float = 1e-5,
        dropout_rate: float = 0.1,
        features_extractor_class: type | None = None,
        latent_dim: int | None = None,
        **kwargs: Any,
    ) -> None:
        validation.choice("stochastic", stochastic, POLICY_STOCHASTIC)
        validation.choice("inference", inference, INFERENCE_MODES)
        validation.applies("kl_coef", kl_coef, 1e-5, stochastic == "hp", "stochastic='hp' (HP-A2C, HP-PPO)")
        validation.applies(
            "dropout_rate", dropout_rate, 0.1, stochastic == "dropout", "stochastic='dropout' (Dropout-A2C, Dropout-PPO)"
        )
        validation.applies("n_votes", n_votes, 5, inference == "vote", "inference='vote'")
        validation.number("kl_coef", kl_coef, low=0.0)
        dropout_rate = validation.probability("dropout_rate", dropout_rate)
        if not dropout_rate < 1:
            raise ValueError(f"dropout_rate must be in [0, 1), got {dropout_rate!r}")
        validation.choice("inference", inference, INFERENCE_MODES)
        validation.integer("n_votes", n_votes, low=1)
        layer = SALayer(sa_width_of(sa_width, 512, latent_dim=latent_dim), stochastic, sigma, neg_log_var, activation)
        if net_arch is not None:
            net_arch = net_arch_list("net_arch (hidden widths shared by both heads)", net_arch)
        if kwargs.get("share_features_extractor") is False:
            raise ValueError("share_features_extractor must be True: both heads read one stochastic layer")
        if features_extractor_class is None:
            features_extractor_class, extractor_kwargs = default_extractor(observation_space)
            if extractor_kwargs and kwargs.get("features_extractor_kwargs") is None:
                kwargs["features_extractor_kwargs"] = extractor_kwargs
        extractor = features_extractor_class
        if net_arch is None:
            net_arch = [64, 64] if extractor is FlattenExtractor else []
        self.sa_layer = layer
        self.stochastic, self.sigma, self.neg_log_var = stochastic, sigma, neg_log_var
        self.sa_width, self.activation = layer.width, activation
        self.inference, self.n_votes = inference, n_votes
        self.kl_coef, self.dropout_rate = float(kl_coef), dropout_rate
        self.last_aux_loss: torch.Tensor | None = None
        self._pinned: torch.Tensor | None = None
        self._shared: tuple[Any, int, torch.Tensor | None] | None = None
        self.last_forward_noise: torch.Tensor | None = None
        super().__init__(
            observation_space, action_space, lr_schedule, list(net_arch), activation_fn, *args,
            features_extractor_class=extractor, **kwargs,
        )  # type: ignore[misc]  # fmt: skip
        self.action_dist = unchecked(self.action_dist)  # SB3's values, without torch's per-call checks

    # --- construction -------------------------------------------------------------------
    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = StochasticLatent(
            self.features_dim, list(self.net_arch), self.activation_fn, self.sa_layer, self.dropout_rate
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            stochastic=self.stochastic, sigma=self.sigma, neg_log_var=self.neg_log_var, sa_width=self.sa_width,
            activation=self.activation, inference=self.inference, n_votes=self.n_votes, kl_coef=self.kl_coef,
            dropout_rate=self.dropout_rate,
        )  # fmt: skip
        return data

    # --- noise protocol -----------------------------------------------------------------
    @property
    def sa(self) -> SharedLayer:
        return self.mlp_extractor.sa

    @property
    def noise_enabled(self) -> bool:
        """The stochastic units' own switch (independent of ``train()`` / ``eval()``)."""
        return self.sa.noise_enabled

    @noise_enabled.setter
    def noise_enabled(self, on: bool) -> None:
        self.sa.noise_enabled = bool(on)

    def pin_noise(self, eps: torch.Tensor | None) -> None:
        """Use ``eps`` (one row per observation) in the next forwards, to replay a rollout."""
        self._pinned = eps

    def unpin_noise(self) -> None:
        self._pinned = None

    def _noise_for(self, batch: int) -> torch.Tensor | None:
        if self._pinned is None:
            return None
        if self._pinned.shape[0] != batch:
            raise ValueError(f"pinned noise has {self._pinned.shape[0]} rows for a batch of {batch}")
        return self._pinned

    def _latent(self, obs: torch.Tensor, **kw: Any) -> torch.Tensor:
        features = cast(torch.Tensor, self.extract_features(obs))  # one shared extractor: one tensor
        return self.mlp_extractor.latent(features, **kw)

    def _shared_latent(self, obs: torch.Tensor) -> torch.Tensor:
        """One z per observation tensor: ``get_distribution`` and ``predict_values`` called on the
        same ``obs`` see the same sample."""
        cached = self._shared
        eps = self._noise_for(obs.shape[0])
        if eps is None and cached is not None and cached[0]() is obs and cached[1] == obs._version:
            eps = cached[2]
        z = self._latent(obs, eps=eps)
        try:
            self._shared = (weakref.ref(obs), obs._version, self.sa.last_eps)
        except TypeError:
            self._shared = None
        return z

    # --- SB3 entry points ---------------------------------------------------------------
    def forward(self, obs: torch.Tensor, deterministic: bool = False) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        latent = self._latent(obs, eps=self._noise_for(obs.shape[0]))
        self.last_forward_noise = self.sa.last_eps
        values = self.value_net(latent)
        distribution = self._get_action_dist_from_latent(latent)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        return actions.reshape((-1, *self.action_space.shape)), values, log_prob  # type: ignore[misc]  # as SB3: gymnasium types shape as optional

    def evaluate_actions(
        self,
        obs: torch.Tensor,  # type: ignore[override]  # tensor observations only, no Dict spaces
        actions: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        latent = self._latent(obs, eps=self._noise_for(obs.shape[0]))
        distribution = self._get_action_dist_from_latent(latent)
        values = self.value_net(latent)
        kl = self.mlp_extractor.last_kl
        if kl is not None and self.kl_coef > 0:
            aux = self.kl_coef * kl.mean()
            self.last_aux_loss = aux.detach()
            values = with_auxiliary_loss(values, aux)
        return values, distribution.log_prob(actions), distribution.entropy()

    def get_distribution(self, obs: torch.Tensor) -> Distribution:  # type: ignore[override]  # tensor observations only
        return self._get_action_dist_from_latent(self._shared_latent(obs))

    def predict_values(self, obs: torch.Tensor) -> torch.Tensor:  # type: ignore[override]  # tensor observations only
        return self.value_net(self._shared_latent(obs))

    def sample_latents(self, obs: torch.Tensor, n_samples: int) -> torch.Tensor:
        """``n_samples`` activations ``act(cat[x, z])`` per observation, ``(n, B, latent)``, the
        features extractor and trunk computed once (the input of MAP / vote / value variance)."""
        validation.integer("n_samples", n_samples, low=1)
        return self._latent(obs, n_samples=n_samples)

    def _predict(self, observation: torch.Tensor, deterministic: bool = False) -> torch.Tensor:  # type: ignore[override]  # tensor observations only
        if not deterministic:
            return self._get_action_dist_from_latent(self._latent(observation)).get_actions(deterministic=False)
        if self.inference == "vote":
            return vote(self.action_net(self.sample_latents(observation, self.n_votes)), self.action_dist)
        latent = self._latent(observation, deterministic=self.inference == "map")
        return self._get_action_dist_from_latent(latent).get_actions(deterministic=True)


class FullyStochasticActPolicy(StochasticActPolicy):
    """FSA3C's layer as a policy: ``StochasticActPolicy`` with ``stochastic="full"`` (both the
    ``x`` and ``z`` channels carry noise)."""

    def __init__(self, *args: Any, stochastic: str = "full", **kwargs: Any) -> None:
        super().__init__(*args, stochastic=stochastic, **kwargs)


class NoisePerUpdate:
    """NoisyNet's schedule for a policy: one noise sample per update, drawn when the policy
    leaves training mode for a new rollout (SB3 calls ``set_training_mode(False)`` there)."""

    training: bool

    def noisy_layers(self) -> list[NoisyLinear]:
        return [m for m in self.modules() if isinstance(m, NoisyLinear)]  # type: ignore[attr-defined]

    def reset_noise(self, n_envs: int = 1) -> None:
        """New noise in every NoisyLinear layer (``n_envs``, from SB3's gSDE signature, is unused)."""
        for m in self.noisy_layers():
            m.reset_noise()

    def set_training_mode(self, mode: bool) -> None:
        if self.training and not mode:
            self.reset_noise()
        super().set_training_mode(mode)  # type: ignore[misc]


class NoisyNetPolicy(NoisePerUpdate, StochasticActPolicy):
    """The NoisyNet rival (Fortunato et al.): the deterministic shared layer (``stochastic="none"``)
    and NoisyLinear policy and value heads. Noise is resampled once per update (when the policy
    leaves training mode for a new rollout) and fixed in between; ``predict(deterministic=True)``
    uses the mean weights (the NoisyNet test protocol).

    :param factorised: factorised Gaussian noise (sigma0 0.5) instead of independent (0.017).
    :param sigma0: the initial noise scale.
    """

    def __init__(self, *args: Any, factorised: bool = False, sigma0: float | None = None, **kwargs: Any) -> None:
        validation.applies(
            "stochastic",
            kwargs.get("stochastic", "none"),
            "none",
            False,
            "StochasticActPolicy (NoisyNet's shared layer is deterministic)",
        )
        kwargs["stochastic"] = "none"
        self.factorised = validation.boolean("factorised", factorised)
        self.sigma0 = None if sigma0 is None else validation.number("sigma0", sigma0, low=0.0, low_open=True)
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        old = cast(nn.Linear, self.action_net)  # SB3's action head for these distributions is one Linear
        self.action_net = NoisyLinear(old.in_features, old.out_features, self.factorised, self.sigma0)
        # SB3 types value_net as nn.Linear; the heads only need latent -> outputs
        self.value_net = NoisyLinear(self.value_net.in_features, 1, self.factorised, self.sigma0)  # type: ignore[assignment]
        # as SB3's _build: the base Optimizer's __init__ has no lr, every optimizer class takes one
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.pop("stochastic", None)
        data.update(factorised=self.factorised, sigma0=self.sigma0)
        return data

    def _predict(self, observation: torch.Tensor, deterministic: bool = False) -> torch.Tensor:  # type: ignore[override]  # tensor observations only
        if not deterministic:
            return super()._predict(observation, False)
        with mean_weights(self):
            return self._get_action_dist_from_latent(self._latent(observation, deterministic=True)).get_actions(True)


POLICY_ALIASES: dict[str, type[StochasticActPolicy]] = {
    "StochasticActPolicy": StochasticActPolicy,
    "FullyStochasticActPolicy": FullyStochasticActPolicy,
    "NoisyNetPolicy": NoisyNetPolicy,
}
"""The names ``saac.A2C`` / ``saac.PPO`` accept besides SB3's (as SB3's ``policies.py`` aliases)."""


def feedforward_variants(algo: str) -> Variants:
    """The feed-forward actor-critic family of ``saac.A2C`` / ``saac.PPO`` (``algo``): one
    :class:`StochasticActPolicy` per kind of shared layer, and the NoisyNet rival."""
    return Variants(
        algo,
        [
            Variant(algo, StochasticActPolicy, {"stochastic": "none"}, summary="the deterministic twin: the SA layer's shapes, z = mu"),
            Variant(f"SA-{algo}", StochasticActPolicy, {"stochastic": "half"}, stochastic_activation=True,
                    summary="SA3C's layer: half deterministic, half stochastic units, z = mu + sigma * eps"),
            Variant(f"FSA-{algo}", StochasticActPolicy, {"stochastic": "full"}, stochastic_activation=True,
                    summary="FSA3C's layer: both channels noisy"),
            Variant(f"HP-{algo}", StochasticActPolicy, {"stochastic": "hp"}, stochastic_activation=True,
                    summary="HPA3C's layer: learned variance, KL to the prior N(f_p(0), sigma^2)"),
            Variant(f"NN-{algo}", NoisyNetPolicy, summary="NoisyNet (Fortunato et al.): noisy policy and value heads"),
            Variant(f"Dropout-{algo}", StochasticActPolicy, {"stochastic": "dropout"}, stochastic_activation=True,
                    summary="the appendix's dropout units on the shared activation"),
        ],
    )  # fmt: skip


A2C_FAMILY = feedforward_variants("A2C")
"""``saac.A2C``'s variants."""
PPO_FAMILY = feedforward_variants("PPO")
"""``saac.PPO``'s variants."""
