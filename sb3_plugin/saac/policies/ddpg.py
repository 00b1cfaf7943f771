"""The DDPG / TD3 actor with stochastic activations (paper section 4.2) and its parameter-noise rival.

One actor serves DDPG and TD3: the features extractor (its own, not the critic's: "DDPG keeps
separate encoders for actor and critic"), an MLP trunk, the SA layer as the last hidden layer
(``cat[x, z]``, ``z = mu + sigma * eps``), then SB3's tanh action head. The paper uses stochastic
activations "to the behavior actor network and not to off-policy training": the actor's
``forward`` is always the MAP path (``z = mu``), which is what SB3's ``TD3.train()`` calls for the
critic target, the actor loss and nothing else; activations are sampled only when the policy is
asked for behaviour actions (``predict(deterministic=False)``, which SB3's ``_sample_action``
calls). The switch is that call path, not ``train()`` / ``eval()`` (SB3 runs rollouts in eval mode).

Variants (``DDPG_VARIANTS`` for ``saac.DDPG``, ``TD3_VARIANTS`` for ``saac.TD3``):

- ``"SDDPG"`` / ``"SA-TD3"``: :class:`StochasticActorPolicy`, half the SA layer's units noisy.
- ``"DDPG"`` / ``"TD3"``: :class:`DeterministicActorPolicy`, the same shapes with ``z = mu``.
- ``"PN-DDPG"`` / ``"PN-TD3"``: :class:`ParamNoisePolicy`, the deterministic actor with LayerNorm,
  acting through a perturbed copy of its weights (Plappert et al., adaptive sigma), and LayerNorm
  in the critic too (Plappert et al.'s reference code).

The critic is SB3's unless a critic setting asks otherwise (``critic_action_layer``,
``critic_layer_norm``, ``final_layer_init``: ``saac.policies.ddpg_critic``); Lillicrap et al.'s
settings are ``critic_action_layer=1, final_layer_init=3e-3, critic_weight_decay=1e-2``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, ClassVar, cast

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import (
    BaseFeaturesExtractor,
    CombinedExtractor,
    FlattenExtractor,
    get_actor_critic_arch,
)
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.td3.policies import TD3Policy
from torch import nn
from torch.func import functional_call

from saac import validation
from saac.eval.inference import INFERENCE_MODES, value_variance, vote
from saac.nn import ACTIVATIONS, STOCHASTIC_MODES, CReLU, StochasticActivation
from saac.policies.ddpg_critic import DDPGCritic, uniform_final_init
from saac.policies.layers import SALayer, default_extractor, mlp, net_arch_list, sa_width_of
from saac.registry import Variant, Variants

_ACTIVATION_MODULES: dict[str, type[nn.Module]] = {
    "leaky_relu": nn.LeakyReLU,
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
    "identity": nn.Identity,
    "crelu": CReLU,
}


@dataclass(frozen=True)
class ActorLayer:
    """The actor's stochastic activation layer ``sa`` (:class:`saac.policies.layers.SALayer`: its
    width ``net_arch[-1]``, ``stochastic`` half / full / none, its noise ``sigma`` or
    ``neg_log_var`` (-log variance, default 6), the non-linearity ``activation`` on ``cat[x, z]``),
    and ``layer_norm`` after every hidden layer (the parameter-noise actor)."""

    sa: SALayer = field(default_factory=lambda: SALayer(300, activation="relu"))
    """The SA layer (SB3's default actor ``[400, 300]``: width 300)."""
    layer_norm: bool = False

    def __post_init__(self) -> None:
        validation.choice("sa.stochastic (the actor's SA layer)", self.sa.stochastic, STOCHASTIC_MODES)
        validation.boolean("layer_norm", self.layer_norm)


ACTOR_SA_LAYER = ("net_arch for the actor", "the SA layer")
"""What the actor's last hidden layer is, for ``net_arch``'s check."""


class StochasticActor(BasePolicy):
    """The DDPG actor with a stochastic activation layer (paper section 4.2 with section 4.1's layer).

    ``h = trunk(phi(s))`` (``net_arch[:-1]``), ``x = W_x h + b_x``, ``z = W_mu h + b_mu + sigma * eps``
    (SA layer of width ``net_arch[-1]``, half of it ``z``), ``a = tanh(W_a act(cat[x, z]) + b_a)``.
    With ``layer_norm`` a LayerNorm follows every hidden layer before its non-linearity (the
    parameter-noise actor of Plappert et al.).

    ``forward(obs)`` is the MAP action (``z = mu``) and is what every update uses;
    ``behaviour(obs)`` samples ``z`` (one ``eps`` per observation) unless ``sa.noise_enabled`` is
    False; ``sample_actions(obs, n)`` gives ``(n, B, action_dim)`` actions from ``n`` sampled
    activations with the features extractor and trunk run once.

    :param net_arch: hidden widths; the last one is the SA layer's (``cat[x, z]``).
    :param activation_fn: the trunk's non-linearity.
    :param layer: the SA layer's settings (:class:`ActorLayer`: its ``sa``, a
        :class:`saac.policies.layers.SALayer` of width ``net_arch[-1]`` with ``stochastic``
        ``"half"`` (SA: z noisy), ``"full"`` (FSA: x and z noisy) or ``"none"`` (z = mu),
        ``sigma`` / ``neg_log_var`` and its ``activation``; ``layer_norm`` after each hidden
        layer, before its non-linearity); none: the SA layer of width ``net_arch[-1]``, SA (half), ReLU.
    Other arguments as SB3's TD3 ``Actor``.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
        layer: ActorLayer | None = None,
    ) -> None:
        super().__init__(
            observation_space, action_space, features_extractor=features_extractor,
            normalize_images=normalize_images, squash_output=True,
        )  # fmt: skip
        net_arch = net_arch_list("net_arch (the actor's hidden widths)", net_arch, last=ACTOR_SA_LAYER)
        layer = ActorLayer(SALayer(net_arch[-1], activation="relu")) if layer is None else layer
        self.layer = layer
        activation, layer_norm = layer.sa.activation, layer.layer_norm
        if layer.sa.width != net_arch[-1]:
            raise ValueError(f"layer.sa.width must be net_arch[-1] (the SA layer), got {layer.sa.width} and {net_arch!r}")
        self.net_arch, self.features_dim, self.activation_fn = net_arch, features_dim, activation_fn

        self.trunk, width = mlp(features_dim, net_arch[:-1], activation_fn, layer_norm=layer_norm)
        # with LayerNorm the non-linearity moves behind it: SA layer (identity) -> LayerNorm -> act
        sa = replace(layer.sa, activation="identity") if layer_norm else layer.sa
        self.sa = cast(StochasticActivation, sa.build(width))
        self.post: nn.Module = (
            nn.Sequential(nn.LayerNorm(net_arch[-1]), _ACTIVATION_MODULES[activation]()) if layer_norm else nn.Identity()
        )
        head_in = net_arch[-1] * (2 if activation == "crelu" else 1)
        self.head = nn.Sequential(nn.Linear(head_in, get_action_dim(action_space)), nn.Tanh())

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            net_arch=self.net_arch, features_dim=self.features_dim, activation_fn=self.activation_fn,
            features_extractor=self.features_extractor, layer=self.layer,
        )  # fmt: skip
        return data

    def latent(self, obs: PyTorchObs, sample: bool = False, n_samples: int | None = None) -> torch.Tensor:
        """What the head reads, ``act(cat[x, z])``: MAP unless ``sample``; ``n_samples`` adds a leading axis."""
        h = self.trunk(self.extract_features(obs, self.features_extractor))
        return self.post(self.sa(h, n_samples=n_samples, deterministic=not sample))

    def forward(self, obs: PyTorchObs) -> torch.Tensor:
        return self.head(self.latent(obs))

    def behaviour(self, obs: PyTorchObs) -> torch.Tensor:
        """The behaviour action: one sampled activation per observation."""
        return self.head(self.latent(obs, sample=True))

    def sample_latents(self, obs: PyTorchObs, n_samples: int) -> torch.Tensor:
        """``n_samples`` sampled activations per observation, ``(n, B, width)``."""
        validation.integer("n_samples", n_samples, low=1)
        return self.latent(obs, sample=True, n_samples=n_samples)

    def sample_actions(self, obs: PyTorchObs, n_samples: int) -> torch.Tensor:
        """The actions of ``n_samples`` sampled activations, ``(n, B, action_dim)`` in [-1, 1]."""
        return self.head(self.sample_latents(obs, n_samples))

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> torch.Tensor:
        return self(observation) if deterministic else self.behaviour(observation)


class ActorPolicy(TD3Policy):
    """The DDPG family's policy: SB3's TD3 policy with a :class:`StochasticActor`; the critics are
    SB3's (or :class:`saac.policies.ddpg_critic.DDPGCritic`). The variant's class (siblings over
    this base) says how it explores: :class:`StochasticActorPolicy` (SDDPG / SA-TD3: behaviour
    actions sample the SA layer, updates use ``z = mu``), :class:`DeterministicActorPolicy`
    (DDPG / TD3: ``z = mu``, the action noise explores), :class:`ParamNoisePolicy` (PN-DDPG / PN-TD3).

    :param stochastic: ``"half"`` (SDDPG: x deterministic, z noisy), ``"full"`` (both noisy) or
        ``"none"`` (the deterministic twin, as ``"DDPG"``).
    :param sigma: activation noise std; or ``neg_log_var`` = -log(variance) (default 6: sigma 0.0498).
    :param activation: the SA layer's non-linearity (default ReLU, SB3's DDPG/TD3 choice).
    :param layer_norm: LayerNorm after each of the actor's hidden layers.
    :param inference: ``predict(deterministic=True)``: ``"map"`` (z = mu), ``"sample"`` (one
        sampled z) or ``"vote"`` (the mean action over ``n_votes`` sampled z, ``saac.eval.vote``).
    :param n_votes: samples for ``inference="vote"``.
    :param net_arch: SB3's (a list, or ``dict(pi=..., qf=...)``); the actor's last hidden layer is
        the SA layer. Default ``[400, 300]``, ``[256, 256]`` after a CNN (SB3's).
    :param sa_width: the SA layer's width (``cat[x, z]``), the keyword every family takes for it:
        here the actor's ``net_arch[-1]``, which it sets (on the default ``net_arch``: the actor's
        last width, the critic's stay); given with ``net_arch``, the two must agree.
    :param features_extractor_class: default ``FlattenExtractor`` for vectors, ``NatureCNN`` for
        images (the paper's conv trunk for 3x80x80 frames), ``CombinedExtractor`` for dicts.
    :param share_features_extractor: default False: actor and critic keep separate encoders (paper).
    :param critic_action_layer: the critic's hidden layer the action joins at: 0 with the input
        (SB3's critic, the default), 1 after the first hidden layer (Lillicrap et al.).
    :param critic_layer_norm: LayerNorm after each of the critic's hidden layers (default False;
        PN-DDPG's default True, Plappert et al.).
    :param critic_weight_decay: L2 weight decay on the critic's linear weights (not its biases or
        LayerNorm) in its optimizer (default 0, SB3's; Lillicrap et al.: 1e-2).
    :param final_layer_init: the actor's and the critic's final layer weights and biases from
        U(-b, b) (Lillicrap et al.: 3e-3 for vectors, 3e-4 for pixels); none (default) keeps
        torch's default init, SB3's.
    Other arguments as SB3's ``TD3Policy``.
    """

    actor: StochasticActor  # type: ignore[assignment]
    actor_target: StochasticActor  # type: ignore[assignment]
    inference_modes: ClassVar[tuple[str, ...]] = INFERENCE_MODES

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        features_extractor_class: type[BaseFeaturesExtractor] | None = None,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[torch.optim.Optimizer] = torch.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 2,
        share_features_extractor: bool = False,
        stochastic: str = "half",
        sigma: float | None = None,
        neg_log_var: float | None = None,
        activation: str = "relu",
        layer_norm: bool = False,
        inference: str = "map",
        n_votes: int = 5,
        critic_action_layer: int = 0,
        critic_layer_norm: bool = False,
        critic_weight_decay: float = 0.0,
        final_layer_init: float | None = None,
        sa_width: int | None = None,
    ) -> None:
        if not isinstance(action_space, spaces.Box):
            raise ValueError(
                f"action_space must be a gymnasium.spaces.Box (continuous actions) for a DDPG/TD3 actor, got {action_space}"
            )
        self.stochastic = validation.choice("stochastic", stochastic, STOCHASTIC_MODES)
        self.sigma, self.neg_log_var = sigma, neg_log_var
        self.activation = validation.choice("activation", activation, ACTIVATIONS)
        self.layer_norm = validation.boolean("layer_norm", layer_norm)
        self.inference = validation.choice("inference", inference, self.inference_modes)
        self.n_votes = validation.integer("n_votes", n_votes, low=1)
        validation.integer("n_critics", n_critics, low=1)
        if features_extractor_class is None:
            features_extractor_class, defaults = _default_extractor(observation_space)
            if features_extractor_kwargs is None:
                features_extractor_kwargs = dict(defaults)
        given = net_arch is not None
        if net_arch is None:
            net_arch = [400, 300] if features_extractor_class in (FlattenExtractor, CombinedExtractor) else [256, 256]
        if not isinstance(net_arch, (list, dict)) or (isinstance(net_arch, dict) and set(net_arch) != {"pi", "qf"}):
            raise ValueError(f"net_arch must be a list of ints or dict(pi=[...], qf=[...]), got {net_arch!r}")
        actor_arch, critic_arch = get_actor_critic_arch(net_arch)
        net_arch_list("net_arch (the actor's hidden widths)", actor_arch, last=ACTOR_SA_LAYER)
        net_arch_list("net_arch (the critic's hidden widths)", critic_arch)
        old_name = "net_arch['pi'][-1]" if isinstance(net_arch, dict) else "net_arch[-1]"
        self.sa_width = sa_width_of(sa_width, actor_arch[-1], **{old_name: actor_arch[-1] if given else None})
        if self.sa_width != actor_arch[-1]:  # sa_width on the default net_arch: the actor's last width, not the critic's
            net_arch = {"pi": [*actor_arch[:-1], self.sa_width], "qf": list(critic_arch)}
        self.sa_layer = SALayer(self.sa_width, self.stochastic, sigma, neg_log_var, self.activation)  # checks sigma, naming it
        self.critic_action_layer = validation.integer(
            f"critic_action_layer (0: with the input, up to the critic's {len(critic_arch)} hidden layers)",
            critic_action_layer, low=0, high=len(critic_arch),
        )  # fmt: skip
        self.critic_layer_norm = validation.boolean("critic_layer_norm", critic_layer_norm)
        self.critic_weight_decay = validation.number("critic_weight_decay", critic_weight_decay, low=0.0)
        self.final_layer_init = (
            None if final_layer_init is None else validation.number("final_layer_init", final_layer_init, low=0.0, low_open=True)
        )
        self._vote_dist = DiagGaussianDistribution(get_action_dim(action_space))
        super().__init__(
            observation_space, action_space, lr_schedule, net_arch, activation_fn, features_extractor_class,
            features_extractor_kwargs, normalize_images, optimizer_class, optimizer_kwargs, n_critics,
            share_features_extractor,
        )  # fmt: skip

    @property
    def explores(self) -> bool:
        """Whether behaviour actions carry the policy's own noise (then no action noise by default)."""
        return self.stochastic != "none"

    def _actor_options(self) -> dict[str, Any]:
        return dict(stochastic=self.stochastic, sigma=self.sigma, neg_log_var=self.neg_log_var,
                    activation=self.activation, layer_norm=self.layer_norm)  # fmt: skip

    def _critic_options(self) -> dict[str, Any]:
        return dict(critic_action_layer=self.critic_action_layer, critic_layer_norm=self.critic_layer_norm,
                    critic_weight_decay=self.critic_weight_decay, final_layer_init=self.final_layer_init)  # fmt: skip

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> StochasticActor:  # type: ignore[override]
        kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        actor = StochasticActor(**kwargs, layer=ActorLayer(self.sa_layer, self.layer_norm))
        if self.final_layer_init is not None:
            uniform_final_init(actor.head[0], self.final_layer_init)  # type: ignore[arg-type]  # head = Linear, Tanh
        return actor.to(self.device)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> Any:
        if self.critic_action_layer == 0 and not self.critic_layer_norm and self.final_layer_init is None:
            return super().make_critic(features_extractor)  # SB3's ContinuousCritic, its parameter names
        kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return DDPGCritic(**kwargs, action_layer=self.critic_action_layer, layer_norm=self.critic_layer_norm,
                          final_layer_init=self.final_layer_init).to(self.device)  # fmt: skip

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        if self.critic_weight_decay > 0:  # L2 on the critic's linear weights only: its own parameter group
            decayed = {id(m.weight) for m in self.critic.modules() if isinstance(m, nn.Linear)}
            params = list(self.critic.parameters())
            groups: list[dict[str, Any]] = [
                {"params": [p for p in params if id(p) in decayed], "weight_decay": self.critic_weight_decay},
                {"params": [p for p in params if id(p) not in decayed]},
            ]
            self.critic.optimizer = self.optimizer_class(groups, lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(self._actor_options(), inference=self.inference, n_votes=self.n_votes)
        data.update(self._critic_options())
        return data

    # --- the noise switch ---------------------------------------------------------------
    @property
    def noise_enabled(self) -> bool:
        """Whether behaviour actions sample (independent of ``train()`` / ``eval()``); off, they are MAP."""
        return self.actor.sa.noise_enabled

    @noise_enabled.setter
    def noise_enabled(self, on: bool) -> None:
        self.actor.sa.noise_enabled = self.actor_target.sa.noise_enabled = validation.boolean("noise_enabled", on)

    # --- acting -------------------------------------------------------------------------
    def behaviour_actions(self, obs: PyTorchObs) -> torch.Tensor:
        """The exploring actions SB3's rollout collects (scaled to [-1, 1])."""
        return self.actor.behaviour(obs)

    def behaviour_samples(self, obs: PyTorchObs, n_samples: int) -> torch.Tensor:
        """``n_samples`` behaviour actions per observation from independent draws of the policy's
        own exploration noise, ``(n, B, action_dim)`` in [-1, 1] (the algorithm's action noise is
        not in them): here sampled activations, MAP while ``noise_enabled`` is off."""
        validation.integer("n_samples", n_samples, low=1)
        if not self.noise_enabled:
            a = self.actor(obs)
            return a.expand(n_samples, *a.shape)
        return self.actor.sample_actions(obs, n_samples)

    def sample_latents(self, obs: PyTorchObs, n_samples: int) -> torch.Tensor:
        """The actor's ``n_samples`` sampled activations per observation, ``(n, B, width)``."""
        return self.actor.sample_latents(obs, n_samples)

    def sample_action_values(self, obs: PyTorchObs, n_samples: int) -> torch.Tensor:
        """The DDPG family's value ``V(s) = Q_1(s, pi_z(s))`` for ``n_samples`` sampled
        activations of the actor, ``(n, B)``: the samples of section 5.4's value variance
        (:func:`saac.value_variance`, :meth:`q_variance`); the critic is deterministic."""
        validation.integer("n_samples", n_samples, low=1)
        actions = self.actor.sample_actions(obs, n_samples)  # (n, B, A)
        n, batch = actions.shape[:2]
        if isinstance(obs, dict):
            repeated: PyTorchObs = {k: v.repeat(n, *([1] * (v.dim() - 1))) for k, v in obs.items()}
        else:
            repeated = obs.repeat(n, *([1] * (obs.dim() - 1)))
        return self.critic.q1_forward(repeated, actions.reshape(n * batch, -1)).reshape(n, batch)  # type: ignore[arg-type]

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> torch.Tensor:
        if not deterministic:
            return self.behaviour_actions(observation)
        if self.inference == "sample":
            return self.actor.behaviour(observation)
        if self.inference == "vote":
            return vote(self.actor.sample_actions(observation, self.n_votes), self._vote_dist)
        return self.actor(observation)

    def q_variance(self, observation: np.ndarray | dict[str, np.ndarray], n: int = 5) -> np.ndarray:
        """Sample variance (ddof 1) of ``Q_1(s, pi(s))`` over ``n`` sampled actor activations: the
        off-policy analogue of section 5.4's value variance (DDPG has no V head). One value per
        observation (a scalar for one unbatched observation); :func:`saac.value_variance`."""
        self.set_training_mode(False)
        return value_variance(self, observation, n)


class StochasticActorPolicy(ActorPolicy):
    """SDDPG's and SA-TD3's policy (paper section 4.2): behaviour actions sample the actor's SA
    layer (``z = mu + sigma * eps``, half its units by default), updates read ``z = mu``."""


class NoActivationNoise:
    """For the actors that explore otherwise (before :class:`ActorPolicy` in the bases): the SA
    layer's shapes with ``z = mu`` everywhere; the activation-noise settings (``stochastic``,
    ``sigma``, ``neg_log_var``) are refused, and ``inference`` can only be ``"map"``."""

    inference_modes: ClassVar[tuple[str, ...]] = ("map",)
    variant_name: ClassVar[str]

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        for key in ("stochastic", "sigma", "neg_log_var"):
            if key in kwargs:
                raise ValueError(
                    f"{key} must not be set for {self.variant_name}: its actor has no activation noise "
                    f"(stochastic is fixed to 'none'); use SDDPG / SA-TD3 for stochastic activations"
                )
        super().__init__(*args, stochastic="none", **kwargs)  # type: ignore[call-arg]

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()  # type: ignore[misc]
        for key in ("stochastic", "sigma", "neg_log_var"):
            data.pop(key, None)
        return data


class DeterministicActorPolicy(NoActivationNoise, ActorPolicy):
    """The DDPG / TD3 baseline (Lillicrap et al.; paper section 4.2): the :class:`StochasticActor`'s
    shapes with ``z = mu`` everywhere, exploring only through the algorithm's action noise."""

    variant_name: ClassVar[str] = "DDPG / TD3"


def perturbable_parameters(actor: StochasticActor) -> list[str]:
    """Names of the actor parameters parameter noise perturbs: all but LayerNorm's and the features
    extractor's ("without randomizing the convolutional layers", paper section 4.2)."""
    frozen = {
        f"{name}.{p}"
        for name, m in actor.named_modules()
        if isinstance(m, nn.LayerNorm)
        for p, _ in m.named_parameters(recurse=False)
    }
    return [n for n, _ in actor.named_parameters() if n not in frozen and not n.startswith("features_extractor.")]


@torch.no_grad()
def perturb(source: StochasticActor, target: StochasticActor, sigma: float) -> None:
    """``target = source + N(0, sigma^2)`` on :func:`perturbable_parameters`, a plain copy elsewhere."""
    target.load_state_dict(source.state_dict())
    names = set(perturbable_parameters(source))
    for name, p in target.named_parameters():
        if name in names:
            p.add_(torch.randn_like(p), alpha=sigma)


class ParamNoisePolicy(NoActivationNoise, ActorPolicy):
    """PN-DDPG's policy: parameter-space noise (Plappert et al., "Parameter Space Noise for
    Exploration"; SB2's ``AdaptiveParamNoiseSpec``) on the deterministic actor with LayerNorm.

    A perturbed copy of the actor, ``theta~ = theta + N(0, sigma^2 I)``, chooses the behaviour
    actions; it is re-drawn from the current actor at every episode end (the algorithm calls
    :meth:`perturb_behaviour_actor`). Every ``adapt_every`` gradient steps an adaptive copy is
    perturbed with the current sigma and the action-space distance
    ``d = sqrt(mean((pi(s) - pi~(s))^2))`` on a replay batch moves sigma: ``sigma / adapt_coef`` if
    ``d > delta``, else ``sigma * adapt_coef`` (:meth:`adapt`). LayerNorm parameters and the
    features extractor are never perturbed. The copies and sigma (a buffer) are part of the
    policy's state, so ``save`` / ``load`` restore them.

    :param sigma0: the initial parameter noise std (default 0.2, a choice: SB2's default is 0.1).
    :param delta: the target action-space distance (default 0.2, as sigma0).
    :param adapt_every: gradient steps between adaptations (50, as SB2's train steps per cycle).
    :param adapt_coef: sigma's multiplicative step (1.01).
    :param layer_norm: must stay True (the method normalises the actor so one sigma fits all layers).
    :param critic_layer_norm: LayerNorm in the critic too (default True: Plappert et al.'s
        reference critic, ``layer_norm=True`` for both networks; False gives the baseline's critic).
    """

    variant_name: ClassVar[str] = "PN-DDPG / PN-TD3"
    perturbed_actor: StochasticActor
    adaptive_actor: StochasticActor
    _sigma: torch.Tensor

    def __init__(
        self,
        *args: Any,
        sigma0: float = 0.2,
        delta: float = 0.2,
        adapt_every: int = 50,
        adapt_coef: float = 1.01,
        layer_norm: bool = True,
        critic_layer_norm: bool = True,
        **kwargs: Any,
    ) -> None:
        if not validation.boolean("layer_norm", layer_norm):
            raise ValueError("layer_norm must be True for PN-DDPG / PN-TD3: parameter noise needs LayerNorm in the actor")
        self.sigma0 = validation.number("sigma0", sigma0, low=0.0, low_open=True)
        self.delta = validation.number("delta", delta, low=0.0, low_open=True)
        self.adapt_every = validation.integer("adapt_every", adapt_every, low=1)
        self.adapt_coef = validation.number("adapt_coef", adapt_coef, low=1.0, low_open=True)
        self._acting_perturbed = True
        self.last_distance: float | None = None
        super().__init__(*args, layer_norm=True, critic_layer_norm=critic_layer_norm, **kwargs)

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        self.perturbed_actor = self._frozen_copy()
        self.adaptive_actor = self._frozen_copy()
        self.register_buffer("_sigma", torch.tensor(self.sigma0, dtype=torch.float64))
        self.perturb_behaviour_actor()

    def _frozen_copy(self) -> StochasticActor:
        copy = self.make_actor(features_extractor=None)
        copy.load_state_dict(self.actor.state_dict())
        copy.requires_grad_(False)
        copy.set_training_mode(False)
        return copy

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(sigma0=self.sigma0, delta=self.delta, adapt_every=self.adapt_every, adapt_coef=self.adapt_coef)
        return data

    @property
    def explores(self) -> bool:
        return True

    @property
    def param_noise_std(self) -> float:
        """The current parameter noise std sigma."""
        return float(self._sigma)

    @property
    def noise_enabled(self) -> bool:
        """Whether behaviour actions come from the perturbed actor (off: the actor itself)."""
        return self._acting_perturbed

    @noise_enabled.setter
    def noise_enabled(self, on: bool) -> None:
        self._acting_perturbed = validation.boolean("noise_enabled", on)

    def perturb_behaviour_actor(self) -> None:
        """Re-draw the acting copy from the current actor with the current sigma."""
        perturb(self.actor, self.perturbed_actor, self.param_noise_std)

    def adapt(self, distance: float) -> float:
        """Move sigma by the action-space ``distance`` of a perturbed copy; returns the new sigma."""
        d = validation.number("distance", distance, low=0.0)
        self._sigma.fill_(self.param_noise_std / self.adapt_coef if d > self.delta else self.param_noise_std * self.adapt_coef)
        return self.param_noise_std

    def param_noise_distance(self, obs: PyTorchObs) -> float:
        """Perturb the adaptive copy with the current sigma; ``sqrt(mean((pi(s) - pi~(s))^2))`` on ``obs``."""
        perturb(self.actor, self.adaptive_actor, self.param_noise_std)
        with torch.no_grad():
            return float(torch.sqrt(torch.mean((self.actor(obs) - self.adaptive_actor(obs)) ** 2)))

    def adapt_param_noise(self, obs: PyTorchObs) -> float:
        """One adaptation step on a batch of observations; returns the distance it measured (also
        kept as ``last_distance``)."""
        distance = self.param_noise_distance(obs)
        self.adapt(distance)
        self.last_distance = distance
        return distance

    def behaviour_actions(self, obs: PyTorchObs) -> torch.Tensor:
        return self.perturbed_actor(obs) if self._acting_perturbed else self.actor(obs)

    def behaviour_samples(self, obs: PyTorchObs, n_samples: int) -> torch.Tensor:
        """The actions of ``n_samples`` independent perturbations of the actor with the current
        sigma (as :func:`perturb` draws them; no copy of the actor is changed), ``(n, B, A)``."""
        validation.integer("n_samples", n_samples, low=1)
        if not self._acting_perturbed:
            a = self.actor(obs)
            return a.expand(n_samples, *a.shape)
        names, sigma = set(perturbable_parameters(self.actor)), self.param_noise_std
        params = dict(self.actor.named_parameters())
        draws = [{k: p + sigma * torch.randn_like(p) if k in names else p for k, p in params.items()} for _ in range(n_samples)]
        return torch.stack([functional_call(self.actor, d, (obs,)) for d in draws])


def _default_extractor(observation_space: gym.Space) -> tuple[type[BaseFeaturesExtractor], dict[str, Any]]:
    if isinstance(observation_space, spaces.Dict):
        return CombinedExtractor, {}
    return default_extractor(observation_space)


def actor_variants(algo: str, sa_name: str, pn_name: str) -> Variants:
    """The DDPG family's actors for ``saac.DDPG`` / ``saac.TD3`` (``algo``)."""
    return Variants(
        algo,
        [
            Variant(algo, DeterministicActorPolicy, summary="the SA actor's shapes with z = mu; action noise explores"),
            Variant(sa_name, StochasticActorPolicy, stochastic_activation=True,
                    summary="the SA actor: z sampled for every behaviour action, no action noise"),
            Variant(pn_name, ParamNoisePolicy, summary="a perturbed copy of the LayerNorm actor explores (Plappert et al.)"),
        ],
    )  # fmt: skip


DDPG_FAMILY = actor_variants("DDPG", "SDDPG", "PN-DDPG")
"""``saac.DDPG``'s variants."""
TD3_FAMILY = actor_variants("TD3", "SA-TD3", "PN-TD3")
"""``saac.TD3``'s variants."""
DDPG_VARIANTS = DDPG_FAMILY.names
"""The variant names ``saac.DDPG`` takes as its ``policy``."""
TD3_VARIANTS = TD3_FAMILY.names
"""The variant names ``saac.TD3`` takes as its ``policy``."""

__all__ = [
    "ActorLayer",
    "DDPG_VARIANTS",
    "TD3_VARIANTS",
    "DeterministicActorPolicy",
    "ParamNoisePolicy",
    "StochasticActor",
    "ActorPolicy",
    "NoActivationNoise",
    "StochasticActorPolicy",
    "perturb",
    "perturbable_parameters",
]
