"""The A3C-LSTM family (paper sections 3, 4.1, 5.2): conv (or MLP) trunk -> LSTMCell -> a
stochastic head layer -> policy and value heads on ``act(cat[x, z])``.

Variants: ``A3C-LSTM`` (z = mu), ``SA3C`` (half stochastic, fixed sigma), ``FSA3C`` (both
channels), ``HPA3C`` (learned variance, KL to ``N(f_p(z_{t-1}), sigma^2)``; ``z_{t-1}`` is part of
the recurrent state), ``NN-A3C`` (NoisyNet policy and value heads), ``Dropout-A3C`` (the
appendix's dropout units, ``stochastic="dropout"`` of the feed-forward policy, on the head layer).
"""

from __future__ import annotations

import contextlib
from typing import Any, NamedTuple, cast

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.distributions import CategoricalDistribution, DiagGaussianDistribution, make_proba_distribution
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import FlattenExtractor
from torch import nn

from saac import validation
from saac.defaults import PAPER_A3C
from saac.eval.inference import INFERENCE_MODES, mean_weights, vote
from saac.nn import HierarchicalPriorActivation, NoisyLinear
from saac.policies.distributions import unchecked
from saac.policies.feedforward import NoisePerUpdate
from saac.policies.layers import (
    SALayer,
    SharedLayer,
    default_extractor,
    lstm_cell,
    mlp,
    net_arch_list,
    old_width_name,
    sa_width_of,
)
from saac.registry import Variant, Variants

LSTM_INITS = ("xavier", "torch")
"""The LSTM's initialisations: ``"xavier"`` (Glorot-uniform weights, zero biases, saac's default)
or ``"torch"`` (``nn.LSTMCell``'s own uniform(-1/sqrt(h), 1/sqrt(h)), which the paper's code kept:
its ``init_weights`` never matches ``LSTMCell``)."""

ADAM_DEFAULTS: dict[str, Any] = {"eps": PAPER_A3C.adam_eps, "foreach": True}
"""The recurrent family's optimizer settings when ``optimizer_kwargs`` is not given: the paper's
Adam eps, and torch's multi-tensor (foreach) Adam, which on CPU gives the single-tensor update's
values bit for bit (tested). torch's default on CPU is the single-tensor loop, one Python step per
parameter; the foreach update trained SA3C on MinAtar 1.02-1.11x faster in three A/B runs (spreads
36-62%; the row in ``benchmarks/minatar_throughput.py`` measures it)."""

SA_KIND = {"A3C-LSTM": "none", "SA3C": "half", "FSA3C": "full", "HPA3C": "hp", "NN-A3C": "none", "Dropout-A3C": "dropout"}
"""Each variant's kind of head layer (``SALayer.stochastic``)."""


class RecurrentState(NamedTuple):
    """Per-env recurrent state: the LSTM's (h, c) and HPA3C's previous sample ``z_{t-1}``
    (zero-width for the other variants)."""

    h: torch.Tensor
    c: torch.Tensor
    z: torch.Tensor

    def detach(self) -> RecurrentState:
        return RecurrentState(self.h.detach(), self.c.detach(), self.z.detach())

    def masked(self, keep: torch.Tensor) -> RecurrentState:
        """Zero the state of envs whose episode starts (``keep`` is 0 there)."""
        k = keep.reshape(-1, 1).to(self.h.dtype)
        return RecurrentState(self.h * k, self.c * k, self.z * k)

    def numpy(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return tuple(t.detach().cpu().numpy() for t in self)  # type: ignore[return-value]


class StepOutput(NamedTuple):
    latent: torch.Tensor
    state: RecurrentState
    kl: torch.Tensor | None
    eps: torch.Tensor | None


def _normalized_columns(layer: nn.Linear, std: float) -> nn.Linear:
    """The paper code's head init: Gaussian rows scaled to norm ``std``, zero bias."""
    with torch.no_grad():
        w = torch.randn_like(layer.weight)
        layer.weight.copy_(w * std / w.pow(2).sum(1, keepdim=True).sqrt())
        layer.bias.zero_()
    return layer


def episode_starts_in(episode_start: np.ndarray | torch.Tensor | None, n: int, device: torch.device) -> torch.Tensor:
    """``predict``'s ``episode_start`` as ``n`` floats on ``device`` (zeros if None: no episode starts)."""
    if episode_start is None:
        return torch.zeros(n, device=device)
    starts = np.asarray(episode_start, dtype=np.float32)
    if starts.size != n:
        raise ValueError(
            f"episode_start must hold one flag per env ({n} observation(s) given: shape ({n},)), got shape {starts.shape}"
        )
    return torch.as_tensor(starts.reshape(n), device=device)


def _check_settings(
    variant: str,
    inference: str,
    kl_coef: float,
    crelu: bool,
    dropout_rate: float,
    factorised: bool,
    sigma0: float | None,
    n_votes: int,
) -> None:
    """The recurrent policy's choices, and the settings that apply to some variants only."""
    validation.choice("variant", variant, VARIANTS)
    validation.choice("inference", inference, INFERENCE_MODES)
    validation.applies("kl_coef", kl_coef, PAPER_A3C.kl_coef, variant == "HPA3C", "HPA3C")
    validation.applies("crelu", crelu, False, variant == "HPA3C", "HPA3C")
    validation.applies("dropout_rate", dropout_rate, 0.1, variant == "Dropout-A3C", "Dropout-A3C")
    validation.applies("factorised", factorised, False, variant == "NN-A3C", "NN-A3C")
    validation.applies("sigma0", sigma0, None, variant == "NN-A3C", "NN-A3C")
    validation.applies("n_votes", n_votes, 5, inference == "vote", "inference='vote'")
    validation.integer("n_votes", n_votes, low=1)
    validation.number("kl_coef", kl_coef, low=0.0)


class RecurrentActing:
    """What the recurrent policies (the A3C-LSTM family's, ACER's) share for users, before
    ``BasePolicy`` in the bases: ``predict`` with sb3-contrib's RecurrentPPO convention (the
    state in and out as arrays, ``episode_start`` zeroing it per env; greedy actions under the
    mean weights, NoisyNet's test protocol) and ``sample_latents`` from such a state. A policy
    gives ``state_type`` (its NamedTuple of tensors), ``initial_state``, one step for users
    (:meth:`_act_for_user`) and its sampled activations after a step (:meth:`_sampled_latents`)."""

    state_type: Any
    device: torch.device
    action_space: gym.Space

    def initial_state(self, n_envs: int) -> Any:
        raise NotImplementedError

    def _carries_state(self) -> bool:
        """False where the policy has no recurrent state to take in (ACER without an LSTM)."""
        return True

    def _state_in(self, state: Any, n: int) -> Any:
        if state is None or not self._carries_state():
            return self.initial_state(n)
        want = self.initial_state(n)
        shapes = [tuple(t.shape) for t in want]
        parts = "(" + ", ".join(self.state_type._fields) + ")"
        expected = f"the state predict returned: {len(shapes)} arrays {parts} of shapes {shapes} for {n} env(s)"
        if not isinstance(state, (tuple, list)) or len(state) != len(shapes):
            raise ValueError(
                f"state must be {expected}, got {type(state).__name__} of {len(state) if hasattr(state, '__len__') else '?'} part(s)"
            )
        got = [tuple(np.shape(s)) for s in state]
        if got != shapes:
            raise ValueError(f"state must be {expected}, got shapes {got} (the number of envs or the policy differs?)")
        return self.state_type(*(torch.as_tensor(s, dtype=torch.float32, device=self.device) for s in state))

    def _act_for_user(
        self, obs: torch.Tensor, state: Any, starts: torch.Tensor, deterministic: bool
    ) -> tuple[torch.Tensor, tuple[np.ndarray, ...] | None]:
        """One step from ``state``: the actions and the state to hand back (None: no state)."""
        raise NotImplementedError

    def _sampled_latents(self, obs: torch.Tensor, state: Any, starts: torch.Tensor, n_samples: int) -> torch.Tensor:
        raise NotImplementedError

    def sample_latents(
        self,
        obs: torch.Tensor,
        n_samples: int,
        state: tuple[np.ndarray, ...] | Any | None = None,
        episode_start: np.ndarray | torch.Tensor | None = None,
    ) -> torch.Tensor:
        """``n_samples`` sampled activations per observation, ``(n, B, width)``, after one
        recurrent step from ``state`` (as ``predict`` takes it; zeros if None) with
        ``episode_start`` zeroing it per env; the trunk and the step run once. The state is not
        advanced (``predict`` does that)."""
        validation.integer("n_samples", n_samples, low=1)
        n = obs.shape[0]
        return self._sampled_latents(obs, self._state_in(state, n), episode_starts_in(episode_start, n, self.device), n_samples)

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Like sb3-contrib's RecurrentPPO: returns (actions, state) and takes the state back;
        ``episode_start`` zeroes the state of envs that begin an episode. Greedy actions follow
        the policy's ``inference``; NoisyNet's greedy actions use the mean weights."""
        policy = cast(BasePolicy, self)
        policy.set_training_mode(False)
        obs, vectorized = policy.obs_to_tensor(observation)
        obs_t = cast(torch.Tensor, obs)  # Box observations: one tensor
        n = obs_t.shape[0]
        state_in, starts = self._state_in(state, n), episode_starts_in(episode_start, n, self.device)
        with torch.no_grad(), mean_weights(policy) if deterministic else contextlib.nullcontext():
            actions, new_state = self._act_for_user(obs_t, state_in, starts, deterministic)
        acts = actions.cpu().numpy()
        space = self.action_space
        if isinstance(space, spaces.Box):
            acts = np.clip(acts.reshape((-1, *space.shape)), space.low, space.high)
        else:  # Discrete: one action per env
            acts = acts.reshape(-1)
        if not vectorized:
            acts = acts.squeeze(axis=0)
        return acts, new_state


class RecurrentStochasticPolicy(RecurrentActing, NoisePerUpdate, BasePolicy):  # type: ignore[misc]  # predict takes the state
    """The paper's A3C-LSTM architecture with a stochastic activation layer after the LSTM.

    :param variant: one of ``A3C-LSTM``, ``SA3C``, ``FSA3C``, ``HPA3C``, ``NN-A3C``, ``Dropout-A3C``.
    :param lstm_hidden_size: LSTMCell width (paper: 512).
    :param sa_width: the SA layer's width, the units of ``cat[x, z]`` read by the heads (paper:
        1024, half of it z; ``head_dim``, its old name, is accepted too).
    :param sigma: noise std, or ``neg_log_var`` = -log variance (paper code default 6; runs used 4);
        for HPA3C it is the prior's std.
    :param crelu: HPA3C's CReLU option on the prior's input and the heads' input.
    :param kl_coef: HPA3C's KL weight psi (paper: 1e-5).
    :param dropout_rate: Dropout-A3C's rate p (its MAP activation is the expectation, no mask).
    :param inference: ``predict(deterministic=True)``: ``"map"``, ``"sample"`` or ``"vote"``.
    :param n_votes: samples for ``"vote"``; trunk and LSTM run once.
    :param net_arch: MLP trunk widths for vector observations (default ``[128]``).
    :param factorised, sigma0: NN-A3C's NoisyNet noise (independent, 0.017 by default).
    :param lstm_init: ``"xavier"`` (default) or ``"torch"``, the paper code's (``LSTM_INITS``).
    :param prob_clamp: None (default: the exact log-softmax), or ``c`` in (0, 0.5): the update's
        log-probability and entropy read the action probabilities clamped to ``[c, 1 - c]``, as the
        paper code did with ``c = 1e-6`` (Discrete actions only).
    """

    def __init__(
        self,
        observation_space: gym.Space,
        action_space: gym.Space,
        lr_schedule: Any,
        variant: str = "SA3C",
        lstm_hidden_size: int = PAPER_A3C.lstm_hidden_size,
        sa_width: int | None = None,
        sigma: float | None = None,
        neg_log_var: float | None = None,
        crelu: bool = False,
        kl_coef: float = PAPER_A3C.kl_coef,
        dropout_rate: float = 0.1,
        inference: str = "map",
        n_votes: int = 5,
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.LeakyReLU,
        factorised: bool = False,
        sigma0: float | None = None,
        features_extractor_class: type | None = None,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[torch.optim.Optimizer] = torch.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        use_sde: bool = False,
        lstm_init: str = "xavier",
        prob_clamp: float | None = None,
        head_dim: int | None = None,
    ) -> None:
        validation.choice("lstm_init", lstm_init, LSTM_INITS)
        if prob_clamp is not None:
            prob_clamp = validation.number("prob_clamp", prob_clamp, low=0.0, low_open=True, high=0.5)
            if not prob_clamp < 0.5 or not isinstance(action_space, spaces.Discrete):
                raise ValueError(
                    f"prob_clamp must be None or a number in (0, 0.5) with a Discrete action space, got {prob_clamp!r} "
                    f"with {action_space}"
                )
        self.lstm_init, self.prob_clamp = lstm_init, prob_clamp
        _check_settings(variant, inference, kl_coef, crelu, dropout_rate, factorised, sigma0, n_votes)
        validation.integer("lstm_hidden_size", lstm_hidden_size, low=2)
        sa_width = sa_width_of(sa_width, PAPER_A3C.head_dim, head_dim=head_dim)
        dropout_rate = validation.probability("dropout_rate", dropout_rate)
        if not dropout_rate < 1:
            raise ValueError(f"dropout_rate must be in [0, 1), got {dropout_rate!r}")
        crelu = validation.boolean("crelu", crelu)
        factorised = validation.boolean("factorised", factorised)
        if net_arch is not None:
            net_arch = net_arch_list("net_arch", net_arch)
        if use_sde:
            raise ValueError("use_sde must be False: the recurrent family explores through its activations")
        if features_extractor_class is None:
            features_extractor_class, defaults = default_extractor(observation_space)
            features_extractor_kwargs = features_extractor_kwargs or defaults
        super().__init__(
            observation_space, action_space, features_extractor_class, features_extractor_kwargs,
            optimizer_class=optimizer_class, optimizer_kwargs=optimizer_kwargs or dict(ADAM_DEFAULTS),
            normalize_images=normalize_images,
        )  # fmt: skip
        self.sa_layer = SALayer(sa_width, SA_KIND[variant], sigma, neg_log_var, "crelu" if crelu else "leaky_relu")
        self.variant, self.lstm_hidden_size, self.sa_width = variant, lstm_hidden_size, sa_width
        self.sigma, self.neg_log_var, self.crelu, self.kl_coef = sigma, neg_log_var, bool(crelu), float(kl_coef)
        self.inference, self.n_votes, self.factorised, self.sigma0 = inference, n_votes, bool(factorised), sigma0
        self.dropout_rate = dropout_rate
        if net_arch is None:
            net_arch = [128] if features_extractor_class is FlattenExtractor else []
        self.net_arch, self.activation_fn = list(net_arch), activation_fn
        self._build_network(action_space)
        # as SB3's _build: the base Optimizer's __init__ has no lr, every optimizer class takes one
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]

    def _build_network(self, action_space: gym.Space) -> None:
        """features extractor -> MLP trunk -> LSTMCell -> the variant's head layer -> policy and
        value heads, built (and initialised) in that order."""
        self.features_extractor = self.make_features_extractor()
        self.trunk, width = mlp(self.features_extractor.features_dim, self.net_arch, self.activation_fn)
        self.lstm = (
            lstm_cell(width, self.lstm_hidden_size) if self.lstm_init == "xavier" else nn.LSTMCell(width, self.lstm_hidden_size)
        )
        self.head, self.z_dim = self._head_layer()
        out = self.head.out_features
        self.action_dist = unchecked(make_proba_distribution(action_space))  # SB3's values, without torch's per-call checks
        if not isinstance(self.action_dist, (CategoricalDistribution, DiagGaussianDistribution)):
            raise ValueError(f"action_space must be Discrete or Box, got {action_space}")
        n_out = (
            int(action_space.n)
            if isinstance(action_space, spaces.Discrete)
            else int(np.prod(cast(spaces.Box, action_space).shape))
        )
        if self.variant == "NN-A3C":
            self.action_net: nn.Module = NoisyLinear(out, n_out, self.factorised, self.sigma0)
            self.value_net: nn.Module = NoisyLinear(out, 1, self.factorised, self.sigma0)
        else:
            self.action_net = _normalized_columns(nn.Linear(out, n_out), 0.01)
            self.value_net = _normalized_columns(nn.Linear(out, 1), 1.0)
        if isinstance(self.action_dist, DiagGaussianDistribution):
            self.log_std = nn.Parameter(torch.zeros(n_out))

    def _head_layer(self) -> tuple[SharedLayer, int]:
        """The layer after the LSTM that the heads read (:attr:`sa_layer`'s), and the width of the
        ``z`` it carries to the next step (HPA3C's prior input; 0 for the others)."""
        layer = self.sa_layer.build(self.lstm_hidden_size, dropout_rate=self.dropout_rate, crelu_prior=self.crelu)
        return layer, layer.z_features if isinstance(layer, HierarchicalPriorActivation) else 0

    head_dim = old_width_name("head_dim")

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            variant=self.variant, lstm_hidden_size=self.lstm_hidden_size, sa_width=self.sa_width, sigma=self.sigma,
            neg_log_var=self.neg_log_var, crelu=self.crelu, kl_coef=self.kl_coef, dropout_rate=self.dropout_rate,
            inference=self.inference,
            n_votes=self.n_votes, net_arch=self.net_arch, activation_fn=self.activation_fn,
            factorised=self.factorised, sigma0=self.sigma0, lstm_init=self.lstm_init, prob_clamp=self.prob_clamp,
        )  # fmt: skip
        return data

    # --- recurrent state ------------------------------------------------------------------
    def initial_state(self, n_envs: int) -> RecurrentState:
        z = torch.zeros(n_envs, self.lstm_hidden_size, device=self.device)
        return RecurrentState(z, z.clone(), torch.zeros(n_envs, self.z_dim, device=self.device))

    # --- one step ---------------------------------------------------------------------------
    def features(self, obs: torch.Tensor) -> torch.Tensor:
        return self.trunk(self.extract_features(obs, self.features_extractor))

    def recur(self, features: torch.Tensor, state: RecurrentState, episode_starts: torch.Tensor) -> RecurrentState:
        """The LSTM step, after zeroing the state of envs whose episode starts here."""
        s = state.masked(1.0 - episode_starts.float())
        h, c = self.lstm(features, (s.h, s.c))
        return RecurrentState(h, c, s.z)

    def head_step(
        self, state: RecurrentState, eps: torch.Tensor | None = None, deterministic: bool = False, n_samples: int | None = None
    ) -> StepOutput:
        """The stochastic head layer on the LSTM output; HPA3C's prior reads ``state.z``,
        the previous step's sample, and the new sample becomes the next ``z``."""
        if isinstance(self.head, HierarchicalPriorActivation):
            h, z_prev = state.h, state.z
            if n_samples is not None:
                h = h.unsqueeze(0).expand(n_samples, *h.shape)
                z_prev = z_prev.unsqueeze(0).expand(n_samples, *z_prev.shape)
            out, z, kl = self.head(h, z_prev, eps=eps, deterministic=deterministic)
            new = state if n_samples is not None else RecurrentState(state.h, state.c, z)
            return StepOutput(out, new, kl, self.head.last_eps)
        out = self.head(state.h, eps=eps, n_samples=n_samples, deterministic=deterministic)
        return StepOutput(out, state, None, self.head.last_eps)

    def distribution(self, latent: torch.Tensor):
        mean = self.action_net(latent)
        if isinstance(self.action_dist, DiagGaussianDistribution):
            return self.action_dist.proba_distribution(mean, self.log_std)
        return self.action_dist.proba_distribution(action_logits=mean)

    def act(self, obs: torch.Tensor, state: RecurrentState, episode_starts: torch.Tensor, deterministic: bool = False):
        """Rollout step: (actions, values, log_probs, new state, noise used)."""
        rec = self.recur(self.features(obs), state, episode_starts)
        out = self.head_step(rec)
        dist = self.distribution(out.latent)
        actions = dist.get_actions(deterministic=deterministic)
        return actions, self.value_net(out.latent).flatten(), dist.log_prob(actions), out.state, out.eps

    def value(self, obs: torch.Tensor, state: RecurrentState, episode_starts: torch.Tensor) -> torch.Tensor:
        rec = self.recur(self.features(obs), state, episode_starts)
        return self.value_net(self.head_step(rec).latent).flatten()

    def evaluate_sequence(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        episode_starts: torch.Tensor,
        state: RecurrentState,
        eps: torch.Tensor | None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """Truncated BPTT over a rollout of ``T`` steps x ``N`` envs from its initial state,
        replaying the rollout's noise: values, log-probs, entropies (T, N) and HPA3C's KL."""
        t_len, n_envs = episode_starts.shape
        feats = self.features(obs.reshape(t_len * n_envs, *obs.shape[2:])).reshape(t_len, n_envs, -1)
        values, log_probs, entropies, kls = [], [], [], []
        for t in range(t_len):
            state = self.recur(feats[t], state, episode_starts[t])
            out = self.head_step(state, eps=None if eps is None else eps[t])
            state = out.state
            values.append(self.value_net(out.latent).flatten())
            if self.prob_clamp is None:
                dist = self.distribution(out.latent)
                log_probs.append(dist.log_prob(actions[t]))
                entropies.append(dist.entropy())
            else:  # the paper code's: log and entropy of the probabilities clamped to [c, 1 - c]
                probs = torch.softmax(self.action_net(out.latent), dim=-1).clamp(self.prob_clamp, 1.0 - self.prob_clamp)
                logs = probs.log()
                log_probs.append(logs.gather(-1, actions[t].long().reshape(-1, 1)).squeeze(-1))
                entropies.append(-(probs * logs).sum(-1))
            if out.kl is not None:
                kls.append(out.kl)
        kl = torch.stack(kls) if kls else None
        return torch.stack(values), torch.stack(log_probs), torch.stack(entropies), kl

    # --- acting for users ------------------------------------------------------------------
    def _predict(self, observation: torch.Tensor, deterministic: bool = False) -> torch.Tensor:  # type: ignore[override]  # tensor observations only
        raise NotImplementedError("use predict(obs, state, episode_start, deterministic)")

    state_type = RecurrentState

    def _sampled_latents(self, obs: torch.Tensor, state: RecurrentState, starts: torch.Tensor, n_samples: int) -> torch.Tensor:
        """The head activations ``act(cat[x, z])``, ``(n, B, sa_width)``, after one LSTM step."""
        return self.head_step(self.recur(self.features(obs), state, starts), n_samples=n_samples).latent

    def _decide(self, rec: RecurrentState, deterministic: bool) -> tuple[torch.Tensor, RecurrentState]:
        """The action after the LSTM step ``rec`` and the state that continues the recurrence."""
        if not deterministic:
            out = self.head_step(rec)
            return self.distribution(out.latent).get_actions(False), out.state
        if self.inference == "vote":
            votes = self.action_net(self.head_step(rec, n_samples=self.n_votes).latent)  # as sample_latents draws them
            out = self.head_step(rec)  # the sample that continues the recurrence (HPA3C)
            return vote(votes, self.action_dist), out.state
        out = self.head_step(rec, deterministic=self.inference == "map")
        return self.distribution(out.latent).get_actions(True), out.state

    def _act_for_user(
        self, obs: torch.Tensor, state: RecurrentState, starts: torch.Tensor, deterministic: bool
    ) -> tuple[torch.Tensor, tuple[np.ndarray, ...]]:
        actions, new_state = self._decide(self.recur(self.features(obs), state, starts), deterministic)
        return actions, new_state.numpy()


def _variant(name: str, doc: str) -> type[RecurrentStochasticPolicy]:
    def __init__(self: RecurrentStochasticPolicy, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("variant", name)
        RecurrentStochasticPolicy.__init__(self, *args, **kwargs)

    cls_name = name.replace("-", "") + "Policy"
    return type(cls_name, (RecurrentStochasticPolicy,), {"__init__": __init__, "__doc__": doc, "__module__": __name__})


A3CLSTMPolicy = _variant("A3C-LSTM", "A3C-LSTM, the deterministic baseline: the head layer with z = mu (same shapes).")
SA3CPolicy = _variant("SA3C", "SA3C (Algorithm 1): half deterministic, half stochastic units, z = mu + sigma * eps.")
FSA3CPolicy = _variant("FSA3C", "FSA3C: both channels of the head layer carry fixed Gaussian noise.")
HPA3CPolicy = _variant("HPA3C", "HPA3C: learned variance, KL to the prior N(f_p(z_{t-1}), sigma^2), weight psi.")
NNA3CPolicy = _variant("NN-A3C", "NoisyNet-A3C: NoisyLinear policy and value heads, noise resampled once per update.")
DropoutA3CPolicy = _variant(
    "Dropout-A3C", "Dropout-A3C (the appendix's dropout units): act(W h + b) * m / (1 - p), m ~ Bernoulli(1 - p); MAP: no mask."
)

RECURRENT_FAMILY = Variants(
    "RecurrentA2C",
    [
        Variant("A3C-LSTM", A3CLSTMPolicy, {"variant": "A3C-LSTM"}, summary="the paper's baseline: the head layer with z = mu"),
        Variant("SA3C", SA3CPolicy, {"variant": "SA3C"}, stochastic_activation=True,
                summary="half deterministic, half stochastic units, z = mu + sigma * eps (Algorithm 1)"),
        Variant("FSA3C", FSA3CPolicy, {"variant": "FSA3C"}, stochastic_activation=True, summary="both channels noisy"),
        Variant("HPA3C", HPA3CPolicy, {"variant": "HPA3C"}, stochastic_activation=True,
                summary="learned variance, KL to the prior N(f_p(z_{t-1}), sigma^2)"),
        Variant("NN-A3C", NNA3CPolicy, {"variant": "NN-A3C"}, summary="NoisyNet-A3C: noisy policy and value heads"),
        Variant("Dropout-A3C", DropoutA3CPolicy, {"variant": "Dropout-A3C"}, stochastic_activation=True,
                summary="the appendix's dropout units after the LSTM"),
    ],
)  # fmt: skip
"""``saac.RecurrentA2C``'s variants (the A3C-LSTM family)."""
VARIANTS = RECURRENT_FAMILY.names
"""The variant names ``saac.RecurrentA2C`` takes as its ``policy``."""
