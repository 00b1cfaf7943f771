"""The DQN family's Q-networks and their exploration noise: SA-DQN, NN-DQN and the twin DQN.

One Q-network class serves every variant, for SB3's ``DQN`` and sb3-contrib's ``QRDQN`` alike:
a features extractor, an MLP trunk (``net_arch[:-1]``), the last hidden layer (``net_arch[-1]``)
and a linear head with one output per action (per quantile and action for QR-DQN). The
variants differ only in that last part:

- ``"SA-DQN"`` / ``"SA-QRDQN"`` (:class:`StochasticQPolicy`): the last hidden layer is the paper's
  SA layer, ``x = W_x h + b_x``, ``z = W_mu h + b_mu + sigma * eps``, output ``act(cat[x, z])``
  (section 4.1). Acting samples ``eps`` (one draw per observation); the update reads the MAP
  activations (``z = mu``) in the online and the target network unless ``update_activations``
  says otherwise (see :class:`StochasticQPolicy` for why).
- ``"NN-DQN"`` / ``"NN-QRDQN"`` (:class:`NoisyQPolicy`): NoisyNet-DQN as Fortunato et al. 2018
  specify it: every fully connected layer (trunk, hidden, head; not the convolutions) is a
  factorised Gaussian noisy linear layer, sigma0 = 0.5. Every forward pass of a network draws
  new noise first: each acting step acts on a fresh draw, and in each update the online and
  the target network draw their own, independent noise (their Algorithm 1). At test the mean
  weights act.
- ``"DQN"`` / ``"QRDQN"`` (:class:`DeterministicQPolicy`): the SA layer's shapes with ``z = mu``,
  exploring only through the algorithm's epsilon-greedy.

Inference (``predict(deterministic=True)``), as the other families: ``"map"`` (``z = mu``; the
mean weights for NoisyNet), ``"sample"`` (one draw of the noise, greedy action) or ``"vote"`` (the
majority of the greedy actions of ``n_votes`` draws, ``saac.eval.vote``). ``sample_q_values(obs,
n)`` gives the action values of ``n`` independent draws, the input of the vote, of
:func:`saac.value_variance` and of the live ``saac/q_variance`` probe.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, ClassVar, cast

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from sb3_contrib.qrdqn.policies import QRDQNPolicy
from stable_baselines3.common.distributions import CategoricalDistribution
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, CombinedExtractor, NatureCNN
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.dqn.policies import DQNPolicy
from torch import nn

from saac import validation
from saac.eval.inference import INFERENCE_MODES, mean_weights, value_variance, vote
from saac.nn import ACTIVATIONS, STOCHASTIC_MODES, NoisyLinear, StochasticActivation
from saac.policies.layers import SALayer, default_extractor, mlp, net_arch_list, sa_width_of
from saac.policies.minatar import MinAtarConvTrunk, MinAtarTrunk, is_minatar_frame
from saac.policies.trunks import PaperConvTrunk
from saac.registry import Variant, Variants

"""Where a Q-network's exploration noise lives: the SA layer, NoisyNet's weights, nowhere."""
UPDATE_ACTIVATIONS = ("map", "online", "both")
"""SA-DQN's activations in the update: MAP in both networks, sampled in the online one only, sampled in both."""

SA_SETTINGS = ("stochastic", "sigma", "neg_log_var", "activation", "update_activations")
NOISY_SETTINGS = ("sigma0", "factorised")


@dataclass(frozen=True)
class QLayer:
    """A Q-network's exploration noise. ``noise``: ``"activations"`` (the SA layer ``sa``
    describes, :class:`saac.policies.layers.SALayer`: its width ``net_arch[-1]``, ``stochastic``
    ``"half"`` or ``"full"``, ``sigma`` or ``neg_log_var``, the non-linearity ``activation`` on
    ``cat[x, z]``), ``"weights"`` (NoisyNet: noisy linear layers with ``sigma0``, factorised noise
    unless ``factorised`` is False; ``sa`` unused) or ``"none"`` (the SA layer with ``z = mu``)."""

    noise: str = "activations"
    sa: SALayer = field(default_factory=lambda: SALayer(64, activation="relu"))
    """The SA layer (SB3's default Q-network ``[64, 64]``: width 64)."""
    sigma0: float = 0.5
    factorised: bool = True

    def __post_init__(self) -> None:
        validation.choice("noise", self.noise, ("activations", "weights", "none"))
        validation.choice("sa.stochastic (a Q-network's SA layer)", self.sa.stochastic, STOCHASTIC_MODES)


class StochasticQNetwork(BasePolicy):
    """The Q-network of the DQN family (see the module docstring for the variants).

    ``h = trunk(phi(s))``; the last hidden layer is the SA layer ``act(cat[x, z])`` (noise
    ``"activations"`` or ``"none"``) or a noisy linear layer and ``activation_fn`` (``"weights"``);
    ``Q(s, .) = W_q . + b_q`` (noisy for ``"weights"``), ``(B, A)``, or ``(B, n_quantiles, A)``
    quantiles for QR-DQN.

    ``forward(obs)`` is what SB3's update calls: it samples iff ``update_sample`` (set by the
    policy for the online and the target network); :meth:`q_values` takes the choice explicitly;
    :meth:`sample_q` draws ``n`` independent samples at once.

    :param net_arch: hidden widths; the last one is the SA layer's (the width of ``cat[x, z]``) or
        the last noisy hidden layer's.
    :param activation_fn: the trunk's non-linearity (and the noisy hidden layer's).
    :param layer: the exploration noise (:class:`QLayer`); none: the SA layer (half) of width
        ``net_arch[-1]`` with ReLU.
    :param n_quantiles: None for DQN's one value per action, else QR-DQN's quantiles per action.
    Other arguments as SB3's ``QNetwork``.
    """

    action_space: spaces.Discrete

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Discrete,
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        net_arch: list[int],
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
        layer: QLayer | None = None,
        n_quantiles: int | None = None,
    ) -> None:
        super().__init__(
            observation_space, action_space, features_extractor=features_extractor, normalize_images=normalize_images
        )
        self.net_arch = check_net_arch(net_arch)
        layer = QLayer(sa=SALayer(self.net_arch[-1], activation="relu")) if layer is None else layer
        self.features_dim, self.activation_fn, self.layer = features_dim, activation_fn, layer
        self.n_quantiles = validation.optional_integer("n_quantiles", n_quantiles, low=1)
        self.n_actions = int(action_space.n)
        noisy = layer.noise == "weights"

        def linear(n_in: int, n_out: int) -> nn.Module:
            return NoisyLinear(n_in, n_out, layer.factorised, layer.sigma0) if noisy else nn.Linear(n_in, n_out)

        self.trunk, width = mlp(features_dim, self.net_arch[:-1], activation_fn, linear=linear)
        self.sa: StochasticActivation | None = None  # the SA layer, or None and a noisy ``hidden`` layer
        if noisy:
            self.hidden = nn.Sequential(linear(width, self.net_arch[-1]), activation_fn())
            head_in = self.net_arch[-1]
        else:
            if layer.sa.width != self.net_arch[-1]:
                raise ValueError(
                    f"layer.sa.width must be net_arch[-1] (the SA layer), got {layer.sa.width} and {self.net_arch!r}"
                )
            sa = layer.sa if layer.noise == "activations" else replace(layer.sa, stochastic="none")
            self.sa = cast(StochasticActivation, sa.build(width))
            head_in = self.sa.out_features
        self.head = linear(head_in, self.n_actions * (self.n_quantiles or 1))
        self._noisy = tuple(m for m in self.modules() if isinstance(m, NoisyLinear))  # found once: every forward reads it
        self.update_sample = False

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            net_arch=self.net_arch, features_dim=self.features_dim, activation_fn=self.activation_fn,
            features_extractor=self.features_extractor, layer=self.layer, n_quantiles=self.n_quantiles,
        )  # fmt: skip
        return data

    # --- the noise ------------------------------------------------------------------------
    def noisy_layers(self) -> list[NoisyLinear]:
        """The NoisyNet layers (none unless the noise is ``"weights"``)."""
        return list(self._noisy)

    @property
    def noise_enabled(self) -> bool:
        """The noise's own switch (independent of ``train()`` / ``eval()``); off, every path is MAP."""
        return self._noisy[0].noise_enabled if self._noisy else self.sa is not None and self.sa.noise_enabled

    @noise_enabled.setter
    def noise_enabled(self, on: bool) -> None:
        for m in self._noisy:
            m.noise_enabled = on
        if self.sa is not None:
            self.sa.noise_enabled = on

    def reset_noise(self) -> None:
        """A new draw of every noisy layer's noise, from torch's generator."""
        for m in self._noisy:
            m.reset_noise()

    # --- forward paths --------------------------------------------------------------------
    def _out(self, latent: torch.Tensor) -> torch.Tensor:
        q = self.head(latent)
        if self.n_quantiles is None:
            return q
        return q.view(*q.shape[:-1], self.n_quantiles, self.n_actions)  # sb3-contrib's (quantile, action) layout

    def q_values(self, obs: PyTorchObs, sample: bool) -> torch.Tensor:
        """``Q(s, .)`` (quantiles for QR-DQN) with the noise sampled (SA: one ``eps`` per
        observation; NoisyNet: one new draw for the batch) or at its mean (``z = mu``, the mean weights)."""
        features = self.extract_features(obs, self.features_extractor)
        if self.sa is not None:
            return self._out(self.sa(self.trunk(features), deterministic=not sample))
        if not sample:
            with mean_weights(self):
                return self._out(self.hidden(self.trunk(features)))
        if self.noise_enabled:
            self.reset_noise()  # NoisyNet: a new draw for every forward pass (Fortunato et al., Algorithm 1)
        return self._out(self.hidden(self.trunk(features)))

    def forward(self, obs: PyTorchObs) -> torch.Tensor:
        """The update's ``Q(s, .)``: sampled iff ``update_sample``."""
        return self.q_values(obs, self.update_sample)

    @torch.no_grad()
    def sample_q(self, obs: PyTorchObs, n_samples: int) -> torch.Tensor:
        """``Q(s, .)`` under ``n_samples`` independent draws of the noise, ``(n, B, A)`` (QR-DQN:
        ``(n, B, n_quantiles, A)``); the features extractor runs once, the SA layer's trunk too.
        NoisyNet layers keep the noise they held before."""
        validation.integer("n_samples", n_samples, low=1)
        features = self.extract_features(obs, self.features_extractor)
        if self.sa is not None:
            return self._out(self.sa(self.trunk(features), n_samples=n_samples))
        if not self.noise_enabled:
            q = self.q_values(obs, sample=False)
            return q.expand(n_samples, *q.shape)
        kept = [(m, m.eps_w.clone(), m.eps_b.clone()) for m in self._noisy]
        try:
            draws = []
            for _ in range(n_samples):
                self.reset_noise()
                draws.append(self._out(self.hidden(self.trunk(features))))
            return torch.stack(draws)
        finally:
            for m, w, b in kept:
                m.eps_w.copy_(w)
                m.eps_b.copy_(b)

    def action_values(self, q: torch.Tensor) -> torch.Tensor:
        """Expected action values ``(..., A)`` of ``q_values`` / ``sample_q`` outputs (QR-DQN: the
        mean over quantiles)."""
        return q if self.n_quantiles is None else q.mean(dim=-2)

    def _predict(self, observation: PyTorchObs, deterministic: bool = True) -> torch.Tensor:
        return self.action_values(self.q_values(observation, sample=not deterministic)).argmax(dim=-1).reshape(-1)


def check_net_arch(net_arch: Any) -> list[int]:
    """Hidden widths with at least one layer, the last of width >= 2 (the SA or noisy layer)."""
    return net_arch_list(
        "net_arch (the Q-network's hidden widths)", net_arch, last=("net_arch", "the SA or noisy layer of the Q-network")
    )


def default_q_extractor(observation_space: gym.Space) -> tuple[type[BaseFeaturesExtractor], dict[str, Any]]:
    """The features extractor and its keywords the family uses by default: MinAtar's convolution
    for MinAtar frames, the paper's conv trunk for 3x80x80 frames, NatureCNN for other images,
    ``CombinedExtractor`` for dicts, a flattened vector otherwise."""
    if isinstance(observation_space, spaces.Dict):
        return CombinedExtractor, {}
    if is_minatar_frame(observation_space):
        return MinAtarConvTrunk, {}
    return default_extractor(observation_space)


def default_net_arch(extractor: type[BaseFeaturesExtractor]) -> list[int]:
    """The hidden widths after ``extractor`` by default: MinAtar's 128 layer after its convolution
    (MinAtar's network, whose 128 layer becomes the SA or noisy layer), 512 after the image trunks,
    SB3's DQN ``[64, 64]`` otherwise."""
    return {MinAtarConvTrunk: [128], MinAtarTrunk: [128], PaperConvTrunk: [512], NatureCNN: [512]}.get(extractor, [64, 64])


class QNoiseMixin:
    """What the DQN and QR-DQN policies share (before SB3's policy class in the bases): the
    settings of the exploration noise, the Q-networks built with it, the noise switch, the
    inference schemes and the sampled action values. ``noise`` (a class attribute) picks the
    variant; settings another variant takes are refused with a ValueError."""

    noise: ClassVar[str] = "activations"
    variant_name: ClassVar[str] = "SA-DQN / SA-QRDQN"
    explores: ClassVar[bool] = True
    """Whether the policy explores by itself (then no epsilon-greedy by default)."""
    online_name: ClassVar[str] = "q_net"
    target_name: ClassVar[str] = "q_net_target"
    net_args: dict[str, Any]
    _update_features_extractor: Any
    obs_to_tensor: Any
    set_training_mode: Any

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Discrete,
        lr_schedule: Schedule,
        *,
        net_arch: list[int] | None = None,
        features_extractor_class: type[BaseFeaturesExtractor] | None = None,
        features_extractor_kwargs: dict[str, Any] | None = None,
        stochastic: str | None = None,
        sigma: float | None = None,
        neg_log_var: float | None = None,
        activation: str | None = None,
        update_activations: str | None = None,
        sigma0: float | None = None,
        factorised: bool | None = None,
        inference: str = "map",
        n_votes: int = 5,
        sa_width: int | None = None,
        **kwargs: Any,
    ) -> None:
        if not isinstance(action_space, spaces.Discrete):
            raise ValueError(f"action_space must be a gymnasium.spaces.Discrete for a Q-network, got {action_space}")
        given = {k: v for k, v in dict(stochastic=stochastic, sigma=sigma, neg_log_var=neg_log_var, activation=activation,
                 update_activations=update_activations, sigma0=sigma0, factorised=factorised).items() if v is not None}  # fmt: skip
        allowed = {"activations": SA_SETTINGS, "weights": NOISY_SETTINGS, "none": ("activation",)}[self.noise]
        for key in given:
            if key not in allowed:
                raise ValueError(
                    f"{key} must not be set for {self.variant_name}: {self._why_not(key)}; {self.variant_name} takes "
                    f"{allowed or 'no noise settings'}"
                )
        self.stochastic = validation.choice("stochastic (the SA layer's noisy units)", stochastic or "half", ("half", "full"))
        self.sigma, self.neg_log_var = sigma, neg_log_var
        self.activation = validation.choice("activation", activation or "relu", ACTIVATIONS)
        self.update_activations = validation.choice("update_activations", update_activations or "map", UPDATE_ACTIVATIONS)
        self.sigma0 = validation.number("sigma0", 0.5 if sigma0 is None else sigma0, low=0.0, low_open=True)
        self.factorised = validation.boolean("factorised", True if factorised is None else factorised)
        modes = INFERENCE_MODES if self.noise != "none" else ("map",)
        self.inference = validation.choice("inference", inference, modes)
        self.n_votes = validation.integer("n_votes", n_votes, low=1)
        if features_extractor_class is None:
            features_extractor_class, extractor_kwargs = default_q_extractor(observation_space)
            if features_extractor_kwargs is None:
                features_extractor_kwargs = dict(extractor_kwargs)
        arch = check_net_arch(default_net_arch(features_extractor_class) if net_arch is None else net_arch)
        self.sa_width = sa_width_of(sa_width, arch[-1], **{"net_arch[-1]": None if net_arch is None else arch[-1]})
        net_arch = [*arch[:-1], self.sa_width]
        self.sa_layer = SALayer(
            self.sa_width, self.stochastic if self.noise == "activations" else "none", sigma, neg_log_var, self.activation
        )  # checks sigma and neg_log_var, naming them
        self._vote_dist = CategoricalDistribution(int(action_space.n))
        super().__init__(  # type: ignore[call-arg]  # SB3's policy class after this mixin
            observation_space, action_space, lr_schedule, net_arch=net_arch, features_extractor_class=features_extractor_class,
            features_extractor_kwargs=features_extractor_kwargs, **kwargs,
        )  # fmt: skip

    def _why_not(self, key: str) -> str:
        if self.noise == "none":
            return "its Q-network has no noise (z = mu); use SA-DQN or NN-DQN for exploration noise"
        if self.noise == "weights":
            return "its noise is in the weights (NoisyNet), it has no SA layer"
        return "its noise is in the activations (the SA layer), it has no noisy weights"

    @property
    def layer(self) -> QLayer:
        """The Q-networks' noise settings (their SA layer's: :attr:`sa_layer`)."""
        return QLayer(self.noise, self.sa_layer, self.sigma0, self.factorised)

    def make_noise_net(self) -> StochasticQNetwork:
        """A Q-network with its own features extractor (as SB3's ``make_q_net``)."""
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return StochasticQNetwork(**net_args, layer=self.layer).to(self.device)  # type: ignore[attr-defined]

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)  # type: ignore[misc]
        # NoisyNet samples in every forward; SA-DQN where update_activations says
        self.online.update_sample = self.noise == "weights" or self.update_activations in ("online", "both")
        self.target.update_sample = self.noise == "weights" or self.update_activations == "both"

    def _noise_settings(self) -> dict[str, Any]:
        every = dict(stochastic=self.stochastic, sigma=self.sigma, neg_log_var=self.neg_log_var, activation=self.activation,
                     update_activations=self.update_activations, sigma0=self.sigma0, factorised=self.factorised)  # fmt: skip
        allowed = {"activations": SA_SETTINGS, "weights": NOISY_SETTINGS, "none": ("activation",)}[self.noise]
        return {k: v for k, v in every.items() if k in allowed and v is not None}

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()  # type: ignore[misc]
        data.update(self._noise_settings(), inference=self.inference, n_votes=self.n_votes)
        return data

    # --- the networks and the noise switch ------------------------------------------------
    @property
    def online(self) -> StochasticQNetwork:
        """The online Q-network (``q_net``; ``quantile_net`` for QR-DQN)."""
        return cast(StochasticQNetwork, getattr(self, self.online_name))

    @property
    def target(self) -> StochasticQNetwork:
        """The target Q-network (``q_net_target``; ``quantile_net_target`` for QR-DQN)."""
        return cast(StochasticQNetwork, getattr(self, self.target_name))

    @property
    def noise_enabled(self) -> bool:
        """The noise's switch in both networks (independent of ``train()`` / ``eval()``); off, acting
        and the update use ``z = mu`` / the mean weights."""
        return self.online.noise_enabled

    @noise_enabled.setter
    def noise_enabled(self, on: bool) -> None:
        self.online.noise_enabled = self.target.noise_enabled = validation.boolean("noise_enabled", on)

    # --- acting and inference ---------------------------------------------------------------
    def sample_q_values(self, obs: PyTorchObs, n_samples: int) -> torch.Tensor:
        """The online network's action values under ``n_samples`` independent draws of its noise,
        ``(n, B, A)`` (QR-DQN: the mean over quantiles); copies of the MAP values without noise."""
        return self.online.action_values(self.online.sample_q(obs, n_samples))

    def _predict(self, observation: PyTorchObs, deterministic: bool = True) -> torch.Tensor:
        net = self.online
        if deterministic and self.inference == "vote":
            return vote(self.sample_q_values(observation, self.n_votes), self._vote_dist)
        sample = not deterministic or self.inference == "sample"
        return net.action_values(net.q_values(observation, sample)).argmax(dim=-1).reshape(-1)

    def q_variance(self, observation: np.ndarray, n: int = 5) -> np.ndarray:
        """Sample variance (ddof 1) of ``V(s) = max_a Q(s, a)`` over ``n`` draws of the noise, one
        value per observation: section 5.4's value variance for a Q-network
        (:func:`saac.value_variance`, which this calls)."""
        self.set_training_mode(False)
        return value_variance(self, observation, n)


class QNetworkPolicy(QNoiseMixin, DQNPolicy):
    """The DQN family's policy: SB3's ``DQNPolicy`` whose Q-networks are
    :class:`StochasticQNetwork`; the variant's class says what noise they carry
    (:class:`StochasticQPolicy`, :class:`NoisyQPolicy`, :class:`DeterministicQPolicy`, siblings
    over this base). The settings below are SA-DQN's; the others refuse what they cannot use.

    SA-DQN's Q-networks have the paper's SA layer (section 4.1, Algorithm 1) as their last hidden
    layer, ``z = W_mu h + b_mu + sigma * eps``.

    Acting samples ``eps`` for each observation (``predict(deterministic=False)``, which SB3's
    rollout calls); no epsilon-greedy by default (``saac.DQN``): the noise explores.

    The update (``update_activations``), by default ``"map"``: the online ``Q(s, a)`` and the target
    ``max_a' Q'(s', a')`` both read ``z = mu``, so an update on a replay batch is the same, bit for
    bit, with sampling on or off. Why: (1) the layer's sigma is fixed, not learned, so no
    parameter needs a noisy forward in the update (NoisyNet samples there because its sigma is
    trained); (2) a sampled online network adds ``Var_eps[Q(s, a)]`` to the expected squared TD
    error, a penalty that trains the head to ignore ``z``, i.e. trains the exploration away;
    (3) a sampled target's ``max`` over noisy values is biased upwards (``E max >= max E``), on top
    of DQN's own overestimation; (4) the greedy policy tested (MAP) is the one whose values are
    learned; and SDDPG makes the same choice (stochastic activations "in the behaviour network
    and not in off-policy training"). ``"online"`` samples the online network's activations (one
    ``eps`` per replayed transition), ``"both"`` the target's too (independently, as NoisyNet-DQN
    treats its two networks), so that a study can compare.

    :param stochastic: ``"half"`` (SA: ``x`` deterministic, ``z`` noisy) or ``"full"`` (both noisy).
    :param sigma: the activation noise std; or ``neg_log_var`` = -log(variance), the paper code's
        ``s`` (default 6: sigma 0.0498; its published runs used 4).
    :param activation: the non-linearity on ``cat[x, z]`` (default ReLU, as SB3's and MinAtar's DQN).
    :param update_activations: ``"map"`` (default), ``"online"`` or ``"both"`` (see above).
    :param inference: ``predict(deterministic=True)``: ``"map"`` (``z = mu``), ``"sample"`` (one
        sampled ``z``, greedy action) or ``"vote"`` (majority over ``n_votes`` sampled ``z``).
    :param n_votes: samples for ``inference="vote"``.
    :param net_arch: hidden widths; the last is the SA layer's ``cat[x, z]`` (half of it ``z``).
        Default ``[64, 64]`` for vectors, ``[128]`` after MinAtar's convolution
        (:class:`saac.policies.minatar.MinAtarConvTrunk`, the default for MinAtar frames: MinAtar's
        network with its 128 layer as the SA layer), ``[512]`` after image trunks.
    :param sa_width: the SA layer's width (``cat[x, z]``), the keyword every family takes for it:
        here ``net_arch[-1]``, which it sets (the default ``net_arch`` with its last width
        replaced); given with ``net_arch``, the two must agree. NN-DQN's last noisy layer and the
        twin's ``z = mu`` layer take it too.
    Other arguments as SB3's ``DQNPolicy``.
    """

    q_net: StochasticQNetwork  # type: ignore[assignment]
    q_net_target: StochasticQNetwork  # type: ignore[assignment]

    def make_q_net(self) -> StochasticQNetwork:  # type: ignore[override]
        return self.make_noise_net()


class StochasticQPolicy(QNetworkPolicy):
    """SA-DQN's policy: the SA layer (``z = mu + sigma * eps``) as the Q-network's last hidden
    layer, sampled while acting, ``z = mu`` in the update by default (see :class:`QNetworkPolicy`)."""

    noise: ClassVar[str] = "activations"


class NoisyQPolicy(QNetworkPolicy):
    """NN-DQN's policy, NoisyNet-DQN (Fortunato et al. 2018, "Noisy Networks for Exploration",
    section 3.1 and Algorithm 1): every fully connected layer of the Q-network is a noisy linear
    layer ``y = (mu_w + sigma_w * eps_w) x + mu_b + sigma_b * eps_b`` (eq. 9) with factorised
    Gaussian noise ``eps_w = f(e_out) f(e_in)^T``, ``eps_b = f(e_out)``, ``f(e) = sgn(e) sqrt|e|``
    (eq. 11), ``mu ~ U[-1/sqrt(p), 1/sqrt(p)]``, ``sigma = sigma0 / sqrt(p)``, sigma0 = 0.5; the
    convolutions stay deterministic. A new draw for every acting step (one per step for all
    envs) and, in each update, an independent draw for the online and for the target network;
    no epsilon-greedy by default; the mean weights at test (``inference="map"``).

    :param sigma0: the initial noise scale (0.5).
    :param factorised: factorised noise (default, the DQN setting); False: independent noise.
    Other arguments as :class:`StochasticQPolicy`'s (not its SA settings).
    """

    noise: ClassVar[str] = "weights"
    variant_name: ClassVar[str] = "NN-DQN / NN-QRDQN"


class DeterministicQPolicy(QNetworkPolicy):
    """The DQN baseline (Mnih et al. 2015; SB3's DQN): the :class:`StochasticQPolicy`'s shapes
    with ``z = mu`` everywhere, exploring through epsilon-greedy alone. The noise settings are
    refused and ``inference`` can only be ``"map"``."""

    noise: ClassVar[str] = "none"
    variant_name: ClassVar[str] = "DQN / QRDQN"
    explores: ClassVar[bool] = False


class QuantileNetworkPolicy(QNoiseMixin, QRDQNPolicy):
    """The QR-DQN family's policy: sb3-contrib's ``QRDQNPolicy`` (Dabney et al. 2018, quantile
    regression DQN) with :class:`QNetworkPolicy`'s Q-networks, acting, inference and
    ``update_activations``; the head gives ``n_quantiles`` (default 200) quantiles per action,
    the action values are their mean; the variant's class (a sibling over this base) says what
    noise they carry. Other arguments as sb3-contrib's ``QRDQNPolicy``."""

    online_name: ClassVar[str] = "quantile_net"
    target_name: ClassVar[str] = "quantile_net_target"
    quantile_net: StochasticQNetwork  # type: ignore[assignment]
    quantile_net_target: StochasticQNetwork  # type: ignore[assignment]

    def make_quantile_net(self) -> StochasticQNetwork:  # type: ignore[override]
        return self.make_noise_net()


class StochasticQuantilePolicy(QuantileNetworkPolicy):
    """SA-QRDQN's policy: the SA layer in the quantile network, as :class:`StochasticQPolicy`."""

    noise: ClassVar[str] = "activations"


class NoisyQuantilePolicy(QuantileNetworkPolicy):
    """NN-QRDQN's policy: :class:`NoisyQPolicy`'s NoisyNet layers on the quantile head."""

    noise: ClassVar[str] = "weights"
    variant_name: ClassVar[str] = "NN-DQN / NN-QRDQN"


class DeterministicQuantilePolicy(QuantileNetworkPolicy):
    """The QR-DQN baseline: the SA layer's shapes with ``z = mu``, epsilon-greedy exploration."""

    noise: ClassVar[str] = "none"
    variant_name: ClassVar[str] = "DQN / QRDQN"
    explores: ClassVar[bool] = False


DQN_FAMILY = Variants(
    "DQN",
    [
        Variant("DQN", DeterministicQPolicy, summary="epsilon-greedy DQN: the SA layer's shapes with z = mu"),
        Variant("SA-DQN", StochasticQPolicy, stochastic_activation=True,
                summary="the SA layer as the last hidden layer, z sampled for each action; no epsilon"),
        Variant("NN-DQN", NoisyQPolicy, summary="NoisyNet-DQN (Fortunato et al. 2018); no epsilon"),
        Variant("Greedy-DQN", DeterministicQPolicy, algo_kwargs={"epsilon_greedy": False},
                summary="DQN acting greedily after the random warm-up (no epsilon, no noise): the exploration control"),
        Variant("Eps10k-DQN", DeterministicQPolicy, algo_kwargs={"exploration_final_eps": 0.01, "exploration_steps": 10_000},
                summary="epsilon-greedy DQN with a short schedule: 1 -> 0.01 over the 10k steps after learning_starts"),
    ],
)  # fmt: skip
"""``saac.DQN``'s variants."""
QRDQN_FAMILY = Variants(
    "QRDQN",
    [
        Variant("QRDQN", DeterministicQuantilePolicy, summary="epsilon-greedy QR-DQN: the SA layer's shapes with z = mu"),
        Variant("SA-QRDQN", StochasticQuantilePolicy, stochastic_activation=True, summary="QR-DQN with the SA layer; no epsilon"),
        Variant("NN-QRDQN", NoisyQuantilePolicy, summary="QR-DQN with NoisyNet layers; no epsilon"),
    ],
)  # fmt: skip
"""``saac.QRDQN``'s variants."""
DQN_VARIANTS = DQN_FAMILY.names
"""The variant names ``saac.DQN`` takes as its ``policy``."""
QRDQN_VARIANTS = QRDQN_FAMILY.names
"""The variant names ``saac.QRDQN`` takes as its ``policy``."""

__all__ = [
    "DQN_VARIANTS",
    "QRDQN_VARIANTS",
    "UPDATE_ACTIVATIONS",
    "DeterministicQPolicy",
    "DeterministicQuantilePolicy",
    "NoisyQPolicy",
    "NoisyQuantilePolicy",
    "QLayer",
    "QNoiseMixin",
    "StochasticQNetwork",
    "QNetworkPolicy",
    "QuantileNetworkPolicy",
    "StochasticQPolicy",
    "StochasticQuantilePolicy",
    "check_net_arch",
    "default_net_arch",
    "default_q_extractor",
]
