"""The ACER family's policies (paper section 4.2): ACER, SACER and NN-ACER.

One network: the features extractor (the paper's conv trunk for 3x80x80 frames, an MLP for
vectors), an optional ``LSTMCell``, the shared stochastic activation layer ``act(cat[x, z])``,
then two heads on it: the policy ``pi(a|x)`` (logits) and ``Q(x, a)`` (one output per action).
``V(x) = sum_a pi(a|x) Q(x, a)`` is not a head of its own (Wang et al. 2017, discrete ACER).
An average policy network of the same shape (``theta_a <- alpha theta_a + (1 - alpha) theta``)
sits beside it for the trust region; it is saved with the policy and never trained.

Variants (``ACER_VARIANTS``, the names ``saac.ACER`` takes as its ``policy``):

- ``"ACER"``: :class:`ACERPolicy`, the deterministic twin (``z = mu``, same shapes).
- ``"SACER"``: :class:`SACERPolicy`, half the shared layer's units stochastic,
  ``z = mu + sigma * eps`` (the paper's SA layer), sampled in rollouts and in replayed updates.
- ``"NN-ACER"``: :class:`NNACERPolicy`, NoisyNet policy and Q heads, noise resampled once per
  update, mean weights at test.

``lstm=True`` (a policy keyword) puts an ``LSTMCell`` between the trunk and the shared layer; the
algorithm then stores the state at the start of each replayed segment and restarts it there.
"""

from __future__ import annotations

import contextlib
from typing import Any, NamedTuple, cast

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.distributions import CategoricalDistribution
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.sb2_compat.rmsprop_tf_like import RMSpropTFLike
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor
from stable_baselines3.common.type_aliases import Schedule
from torch import nn

from saac import validation
from saac.defaults import PAPER_A3C
from saac.eval.inference import INFERENCE_MODES, mean_weights, vote
from saac.nn import NoisyLinear, StochasticActivation
from saac.policies.distributions import UncheckedCategoricalDistribution
from saac.policies.feedforward import NoisePerUpdate
from saac.policies.layers import SALayer, default_extractor, lstm_cell, mlp, net_arch_list, old_width_name, sa_width_of
from saac.policies.recurrent import RecurrentActing
from saac.registry import Variant, Variants

_STOCHASTIC = {"ACER": "none", "SACER": "half", "NN-ACER": "none"}


class ACERState(NamedTuple):
    """Per-env LSTM state ``(h, c)``, each ``(n_envs, lstm_hidden_size)``; zero-width without an LSTM."""

    h: torch.Tensor
    c: torch.Tensor

    def detach(self) -> ACERState:
        return ACERState(self.h.detach(), self.c.detach())

    def masked(self, keep: torch.Tensor) -> ACERState:
        """Zero the state of envs whose episode starts (``keep`` is 0 there)."""
        k = keep.reshape(-1, 1).to(self.h.dtype)
        return ACERState(self.h * k, self.c * k)

    def numpy(self) -> tuple[np.ndarray, np.ndarray]:
        return self.h.detach().cpu().numpy(), self.c.detach().cpu().numpy()


class ActOutput(NamedTuple):
    """One rollout step: the sampled actions, the behaviour probabilities ``mu(.|x)`` they were
    drawn from, the state that continues the recurrence and the activation noise used (or None)."""

    actions: torch.Tensor
    probs: torch.Tensor
    state: ACERState
    eps: torch.Tensor | None


class SegmentOutput(NamedTuple):
    """A segment of ``T + 1`` steps x ``N`` envs through the network: ``logits`` and ``q``
    ``(T + 1, N, A)``, the activation noise used ``(T + 1, N, w)`` (None if nothing was sampled)
    and the LSTM state after each step (``(T + 1, N, H)`` each; zero-width without an LSTM)."""

    logits: torch.Tensor
    q: torch.Tensor
    eps: torch.Tensor | None
    states: ACERState


def _head(latent_dim: int, n_out: int, gain: float, noisy: bool, factorised: bool, sigma0: float | None) -> nn.Module:
    if noisy:
        return NoisyLinear(latent_dim, n_out, factorised, sigma0)
    layer = nn.Linear(latent_dim, n_out)
    nn.init.orthogonal_(layer.weight, gain=gain)  # small policy logits at start: a near-uniform pi
    nn.init.zeros_(layer.bias)
    return layer


class ACERNetwork(nn.Module):
    """features extractor -> MLP trunk -> optional LSTMCell -> shared layer (the Gaussian SA layer
    ``layer`` describes: :class:`saac.policies.layers.SALayer`) -> policy and Q heads. The policy
    owns two of these (the trained one and the average one)."""

    def __init__(
        self,
        features_extractor: BaseFeaturesExtractor,
        net_arch: list[int],
        activation_fn: type[nn.Module],
        lstm_hidden_size: int,
        layer: SALayer,
        n_actions: int,
        noisy: bool,
        factorised: bool,
        sigma0: float | None,
    ) -> None:
        super().__init__()
        self.features_extractor = features_extractor
        self.trunk, width = mlp(features_extractor.features_dim, net_arch, activation_fn)
        self.lstm: nn.LSTMCell | None = None
        if lstm_hidden_size > 0:
            self.lstm = lstm_cell(width, lstm_hidden_size)
            width = lstm_hidden_size
        self.lstm_hidden_size = lstm_hidden_size
        self.sa = cast(StochasticActivation, layer.build(width))  # ACER's kinds: half or none
        self.policy_head = _head(self.sa.out_features, n_actions, 0.01, noisy, factorised, sigma0)
        self.q_head = _head(self.sa.out_features, n_actions, 1.0, noisy, factorised, sigma0)

    def recur(self, features: torch.Tensor, state: ACERState, episode_starts: torch.Tensor) -> ACERState:
        """One LSTM step after zeroing the state of envs whose episode starts; without an LSTM
        the features pass through as ``h``."""
        if self.lstm is None:
            return ACERState(features, state.c)
        s = state.masked(1.0 - episode_starts.float())
        h, c = self.lstm(features, (s.h, s.c))
        return ACERState(h, c)

    def heads(self, latent: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.policy_head(latent), self.q_head(latent)


class ExpectedQ(nn.Module):
    """``V(x) = sum_a pi(a|x) Q(x, a)`` from the shared activation: the ``value_net`` that
    ``saac.eval`` reads (``sampled_values``, ``value_variance``). Holds the heads without owning them."""

    def __init__(self, network: ACERNetwork) -> None:
        super().__init__()
        self.__dict__["network"] = network  # not a submodule: its parameters belong to the policy

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        logits, q = self.__dict__["network"].heads(latent)
        return (torch.softmax(logits, -1) * q).sum(-1, keepdim=True)


class ACERPolicy(RecurrentActing, NoisePerUpdate, BasePolicy):  # type: ignore[misc]  # predict takes the state
    """The ACER family's policy (Wang et al. 2017; paper section 4.2): ``pi(a|x)`` and ``Q(x, a)``
    heads on one shared activation ``act(cat[x, z])``, plus the average policy network.

    :param variant: ``"ACER"`` (``z = mu``), ``"SACER"`` (the SA layer, ``z = mu + sigma * eps``)
        or ``"NN-ACER"`` (NoisyLinear policy and Q heads).
    :param net_arch: MLP widths after the features extractor (default ``[64, 64]`` for vector
        observations, none for images).
    :param lstm: put an ``LSTMCell`` of ``lstm_hidden_size`` between the trunk and the shared layer.
    :param lstm_hidden_size: the LSTM's width (the paper's A3C-LSTM: 512).
    :param sa_width: the SA layer's width, the units of ``cat[x, z]`` read by the heads (half of
        it ``z``; default 512; ``latent_dim``, its old name, is accepted too).
    :param sigma: SACER's noise std, or ``neg_log_var`` = -log variance (default 6, sigma 0.0498).
    :param activation: non-linearity on ``cat[x, z]`` (the paper: leaky ReLU).
    :param inference: ``predict(deterministic=True)``: ``"map"`` (z = mu), ``"sample"`` (one
        sampled z, greedy action) or ``"vote"`` (majority over ``n_votes`` sampled z).
    :param n_votes: samples for ``"vote"``.
    :param factorised, sigma0: NN-ACER's NoisyNet noise (independent, sigma0 0.017 by default).
    :param optimizer_class, optimizer_kwargs: the optimizer of the trained network: ACER's RMSprop
        (alpha 0.99, eps 1e-5) as TensorFlow's, whose running mean square starts at 1 (SB3's
        ``RMSpropTFLike``; torch's starts at 0, so its first steps move every weight by about
        ``lr / sqrt(1 - alpha) = 10 lr``, which can blow up the Q head on images); the average
        network is not optimised.
    """

    action_dist: CategoricalDistribution
    latent_dim = old_width_name("latent_dim")

    def __init__(
        self,
        observation_space: gym.Space,
        action_space: gym.Space,
        lr_schedule: Schedule,
        variant: str = "ACER",
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        lstm: bool = False,
        lstm_hidden_size: int = PAPER_A3C.lstm_hidden_size,
        sigma: float | None = None,
        neg_log_var: float | None = None,
        activation: str = "leaky_relu",
        sa_width: int | None = None,
        inference: str = "map",
        n_votes: int = 5,
        factorised: bool = False,
        sigma0: float | None = None,
        features_extractor_class: type[BaseFeaturesExtractor] | None = None,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[torch.optim.Optimizer] = RMSpropTFLike,
        optimizer_kwargs: dict[str, Any] | None = None,
        latent_dim: int | None = None,
    ) -> None:
        validation.choice("variant", variant, ACER_VARIANTS)
        if not isinstance(action_space, spaces.Discrete):
            raise ValueError(f"action_space must be gymnasium.spaces.Discrete for ACER (discrete actions), got {action_space}")
        if not isinstance(observation_space, spaces.Box):
            raise TypeError(f"observation_space must be a gymnasium.spaces.Box for ACER, got {observation_space}")
        validation.choice("inference", inference, INFERENCE_MODES)
        validation.integer("n_votes", n_votes, low=1)
        width = sa_width_of(sa_width, 512, latent_dim=latent_dim)
        layer = SALayer(width, _STOCHASTIC[variant], sigma, neg_log_var, activation)
        validation.integer("lstm_hidden_size", lstm_hidden_size, low=1)
        lstm = validation.boolean("lstm", lstm)
        factorised = validation.boolean("factorised", factorised)
        if sigma0 is not None:
            validation.number("sigma0", sigma0, low=0.0, low_open=True)
        if net_arch is not None:
            net_arch = net_arch_list("net_arch", net_arch)
        if features_extractor_class is None:
            features_extractor_class, defaults = default_extractor(observation_space)
            features_extractor_kwargs = features_extractor_kwargs or defaults
        super().__init__(
            observation_space, action_space, features_extractor_class, features_extractor_kwargs,
            normalize_images=normalize_images, optimizer_class=optimizer_class,
            optimizer_kwargs={"alpha": 0.99, "eps": 1e-5} if optimizer_kwargs is None else optimizer_kwargs,
        )  # fmt: skip
        if net_arch is None:
            net_arch = [64, 64] if features_extractor_class is FlattenExtractor else []
        self.variant, self.net_arch, self.activation_fn = variant, list(net_arch), activation_fn
        self.lstm, self.lstm_hidden_size, self.sa_layer, self.sa_width = lstm, lstm_hidden_size, layer, width
        self.sigma, self.neg_log_var, self.activation = sigma, neg_log_var, activation
        self.inference, self.n_votes, self.factorised, self.sigma0 = inference, n_votes, factorised, sigma0
        self.n_actions = int(action_space.n)
        self.action_dist = UncheckedCategoricalDistribution(self.n_actions)
        self.net = self._make_network()
        self.average_net = self._make_network()
        self.average_net.load_state_dict(self.net.state_dict())
        self.average_net.requires_grad_(False)
        self.__dict__["_value_view"] = ExpectedQ(self.net)
        # as SB3's _build: the base Optimizer's __init__ has no lr, every optimizer class takes one
        self.optimizer = self.optimizer_class(self.net.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]

    def _make_network(self) -> ACERNetwork:
        return ACERNetwork(
            self.make_features_extractor(), self.net_arch, self.activation_fn, self.lstm_hidden_size if self.lstm else 0,
            self.sa_layer, self.n_actions, self.variant == "NN-ACER", self.factorised, self.sigma0,
        )  # fmt: skip

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            variant=self.variant, net_arch=self.net_arch, activation_fn=self.activation_fn, lstm=self.lstm,
            lstm_hidden_size=self.lstm_hidden_size, sa_width=self.sa_width, sigma=self.sigma,
            neg_log_var=self.neg_log_var, activation=self.activation, inference=self.inference, n_votes=self.n_votes,
            factorised=self.factorised, sigma0=self.sigma0,
        )  # fmt: skip
        return data

    # --- what saac.eval reads -------------------------------------------------------------
    @property
    def action_net(self) -> nn.Module:
        """The policy head (activation -> logits)."""
        return self.net.policy_head

    @property
    def value_net(self) -> nn.Module:
        """activation -> ``V = sum_a pi(a) Q(a)``."""
        return cast(nn.Module, self.__dict__["_value_view"])

    @property
    def noise_features(self) -> int:
        """Width of one activation noise sample (0 unless SACER)."""
        return self.net.sa.noise_features

    # --- recurrent state and one step -------------------------------------------------------
    def initial_state(self, n_envs: int) -> ACERState:
        """Zeros, ``(n_envs, lstm_hidden_size)`` each (zero-width without an LSTM)."""
        width = self.lstm_hidden_size if self.lstm else 0
        z = torch.zeros(n_envs, width, device=self.device)
        return ACERState(z, z.clone())

    def _features(self, network: ACERNetwork, obs: torch.Tensor) -> torch.Tensor:
        return network.trunk(self.extract_features(obs, network.features_extractor))

    def _step(self, obs: torch.Tensor, state: ACERState, episode_starts: torch.Tensor) -> ACERState:
        """Trunk and one LSTM step; ``h`` is the shared layer's input (the features without an LSTM)."""
        return self.net.recur(self._features(self.net, obs), state, episode_starts)

    def act(self, obs: torch.Tensor, state: ACERState, episode_starts: torch.Tensor) -> ActOutput:
        """A rollout step with the behaviour policy: one activation sample (SACER), actions drawn
        from ``mu(.|x)``; the state returned is zero-width without an LSTM."""
        rec = self._step(obs, state, episode_starts)
        logits, _ = self.net.heads(self.net.sa(rec.h))
        eps = self.net.sa.last_eps
        probs = torch.softmax(logits, -1)
        actions = torch.multinomial(probs, 1).squeeze(-1)
        return ActOutput(actions, probs, rec if self.lstm else state, eps)

    def value(self, obs: torch.Tensor, state: ACERState, episode_starts: torch.Tensor) -> torch.Tensor:
        """``V(x) = sum_a pi(a|x) Q(x, a)`` after one step from ``state`` (one sampled activation)."""
        return self.value_net(self.net.sa(self._step(obs, state, episode_starts).h)).flatten()

    # --- segments (the update) -------------------------------------------------------------
    def evaluate_segment(
        self,
        obs: torch.Tensor,
        episode_starts: torch.Tensor,
        state: ACERState,
        eps: torch.Tensor | None = None,
        average: bool = False,
    ) -> SegmentOutput:
        """The network on ``T + 1`` steps x ``N`` envs (the segment and its bootstrap observation),
        the LSTM restarted from ``state`` and zeroed at episode starts; trunk, shared layer and
        heads batched over the segment. ``eps`` replays activation noise (``T`` rows: a fresh row
        is drawn for the bootstrap step; ``T + 1`` rows: all replayed; None: all fresh).
        ``average=True`` runs the average network (NoisyNet heads with the trained network's
        current noise, so the trust region compares parameters, not noise draws)."""
        network = self.average_net if average else self.net
        if average:
            for mine, theirs in zip(self.average_net.modules(), self.net.modules()):
                if isinstance(mine, NoisyLinear) and isinstance(theirs, NoisyLinear):
                    mine.eps_w.copy_(theirs.eps_w)
                    mine.eps_b.copy_(theirs.eps_b)
        t1, n = episode_starts.shape
        feats = self._features(network, obs.reshape(t1 * n, *obs.shape[2:]))
        if network.lstm is None:
            hidden, states = feats, ACERState(feats.new_zeros(t1, n, 0), feats.new_zeros(t1, n, 0))
        else:
            seq = feats.reshape(t1, n, -1)
            hs, cs = [], []
            for t in range(t1):
                state = network.recur(seq[t], state, episode_starts[t])
                hs.append(state.h)
                cs.append(state.c)
            states = ACERState(torch.stack(hs), torch.stack(cs))
            hidden = states.h.reshape(t1 * n, -1)
        width = network.sa.noise_features
        if eps is not None and width > 0:
            eps = eps.reshape(-1, n, width)
            if eps.shape[0] == t1 - 1:
                eps = torch.cat([eps, torch.randn(1, n, width, dtype=eps.dtype, device=eps.device)])
            if eps.shape[0] != t1:
                raise ValueError(f"eps must have {t1 - 1} or {t1} steps of noise, got {eps.shape[0]}")
            eps = eps.reshape(t1 * n, width)
        latent = network.sa(hidden, eps=eps)
        used = network.sa.last_eps
        logits, q = network.heads(latent)
        return SegmentOutput(
            logits.reshape(t1, n, -1), q.reshape(t1, n, -1), None if used is None else used.reshape(t1, n, -1), states
        )

    @torch.no_grad()
    def update_average(self, alpha: float) -> None:
        """``theta_a <- alpha theta_a + (1 - alpha) theta`` over every parameter (Wang et al. 2017)."""
        for avg, p in zip(self.average_net.parameters(), self.net.parameters()):
            avg.mul_(alpha).add_(p, alpha=1.0 - alpha)

    # --- acting for users --------------------------------------------------------------------
    state_type = ACERState

    def _carries_state(self) -> bool:
        return self.lstm

    def _sampled_latents(self, obs: torch.Tensor, state: ACERState, starts: torch.Tensor, n_samples: int) -> torch.Tensor:
        """The shared activations, ``(n, B, latent)``, after the trunk (and one LSTM step)."""
        return self.net.sa(self._step(obs, state, starts).h, n_samples=n_samples)

    def _decide(self, hidden: torch.Tensor, deterministic: bool) -> torch.Tensor:
        sa = self.net.sa
        if not deterministic:
            return self.action_dist.proba_distribution(self.action_net(sa(hidden))).get_actions(False)
        if self.inference == "vote":
            return vote(self.action_net(sa(hidden, n_samples=self.n_votes)), self.action_dist)
        return self.action_net(sa(hidden, deterministic=self.inference == "map")).argmax(-1)

    def _predict(self, observation: torch.Tensor, deterministic: bool = False) -> torch.Tensor:  # type: ignore[override]  # tensor observations only
        """Actions for a batch; with an LSTM, from a zero state (an episode start): ``predict``
        carries the state. Greedy actions follow ``inference``; NN-ACER's use the mean weights."""
        n = observation.shape[0]
        with mean_weights(self) if deterministic else contextlib.nullcontext():
            rec = self._step(observation, self.initial_state(n), torch.ones(n, device=self.device))
            return self._decide(rec.h, deterministic)

    def _act_for_user(
        self, obs: torch.Tensor, state: ACERState, starts: torch.Tensor, deterministic: bool
    ) -> tuple[torch.Tensor, tuple[np.ndarray, ...] | None]:
        """``predict``'s step: the LSTM state goes in and out; without an LSTM it stays None."""
        rec = self._step(obs, state, starts)
        return self._decide(rec.h, deterministic), (rec.numpy() if self.lstm else None)


class SACERPolicy(ACERPolicy):
    """SACER (paper section 4.2): ACER with the SA layer, half deterministic and half stochastic
    units, ``z = mu + sigma * eps``; the activations are sampled while acting and in replayed updates."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("variant", "SACER")
        super().__init__(*args, **kwargs)


class NNACERPolicy(ACERPolicy):
    """NN-ACER (paper section 4.2): NoisyNet (Fortunato et al.) policy and Q heads,
    ``w = mu_w + sigma_w * eps_w``, noise resampled once per update, mean weights at test."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("variant", "NN-ACER")
        super().__init__(*args, **kwargs)


ACER_FAMILY = Variants(
    "ACER",
    [
        Variant("ACER", ACERPolicy, {"variant": "ACER"}, summary="ACER (Wang et al.) with the SA layer's shapes, z = mu"),
        Variant("SACER", SACERPolicy, {"variant": "SACER"}, stochastic_activation=True,
                summary="ACER with the SA layer: half deterministic, half stochastic units"),
        Variant("NN-ACER", NNACERPolicy, {"variant": "NN-ACER"}, summary="ACER with NoisyNet policy and Q heads"),
    ],
)  # fmt: skip
"""``saac.ACER``'s variants."""
ACER_VARIANTS = ACER_FAMILY.names
"""The variant names ``saac.ACER`` takes as its ``policy``."""

__all__ = [
    "ACER_VARIANTS",
    "ACERNetwork",
    "ACERPolicy",
    "ACERState",
    "ActOutput",
    "ExpectedQ",
    "NNACERPolicy",
    "SACERPolicy",
    "SegmentOutput",
]
