"""``saac.DQN``: SB3's DQN with the exploration noise chosen by name (SA-DQN, NN-DQN, DQN)."""

from __future__ import annotations

from typing import Any, ClassVar

import torch
from gymnasium import spaces
from stable_baselines3 import DQN as SB3DQN
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.dqn.policies import DQNPolicy

from saac import validation
from saac.algos.variant import VariantMixin
from saac.callbacks import LiveProbeMixin
from saac.defaults import MINATAR_DQN, REVISITING_RAINBOW_DQN, Hyperparams
from saac.policies.dqn import DQN_FAMILY
from saac.registry import Variants
from saac.resume import ResumableMixin

EPSILON_SETTINGS = ("exploration_fraction", "exploration_initial_eps", "exploration_final_eps", "exploration_steps")
"""The epsilon-greedy settings: SB3's three and ``exploration_steps``."""


class QExplorationMixin(VariantMixin, ResumableMixin):
    """What ``saac.DQN`` and ``saac.QRDQN`` share (before the SB3 class in the bases): the policy is
    a variant name or a subclass of the SB3 policy; the env must have a Discrete action space;
    epsilon-greedy is on for the variants that do not explore by themselves and off (epsilon 0)
    for the noise variants, whose epsilon settings are then refused (they would be ignored);
    ``exploration_steps``, an annealing measured in env steps after ``learning_starts``;
    ``defaults="minatar"`` (MinAtar's DQN settings, :data:`saac.algos.dqn.settings.MINATAR_DQN`);
    the training state of :class:`saac.resume.ResumableMixin` (the replay buffer, the generators,
    the envs' episodes), so that a resumed run loses nothing."""

    VARIANTS: ClassVar[tuple[str, ...]]
    DEFAULT_SETS: ClassVar[dict[str, Hyperparams | None]]
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]]
    policy_base: ClassVar[type[BasePolicy]]
    num_timesteps: int
    learning_starts: int
    exploration_initial_eps: float
    exploration_final_eps: float
    exploration_rate: float
    logger: Any

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule | None = None,
        buffer_size: int | None = None,
        learning_starts: int | None = None,
        batch_size: int | None = None,
        tau: float = 1.0,
        gamma: float | None = None,
        train_freq: int | tuple[int, str] | None = None,
        gradient_steps: int | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        target_update_interval: int | None = None,
        exploration_fraction: float | None = None,
        exploration_initial_eps: float | None = None,
        exploration_final_eps: float | None = None,
        max_grad_norm: float | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: torch.device | str = "auto",
        _init_setup_model: bool = True,
        *,
        defaults: str = "sb3",
        epsilon_greedy: bool | None = None,
        exploration_steps: int | None = None,
        probe: bool = True,
        probe_every: int | None = None,
    ) -> None:
        # None: the defaults= set's value, else the SB3 class's default; the epsilon settings are refused
        # (not ignored) on a variant without epsilon-greedy, so only the given ones pass on
        from_set = dict(
            learning_rate=learning_rate, buffer_size=buffer_size, learning_starts=learning_starts, batch_size=batch_size,
            gamma=gamma, train_freq=train_freq, gradient_steps=gradient_steps, target_update_interval=target_update_interval,
            exploration_fraction=exploration_fraction, exploration_initial_eps=exploration_initial_eps,
            exploration_final_eps=exploration_final_eps, max_grad_norm=max_grad_norm,
        )  # fmt: skip
        kwargs: dict[str, Any] = dict(
            tau=tau, replay_buffer_class=replay_buffer_class, replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage, n_steps=n_steps, stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log, policy_kwargs=policy_kwargs, verbose=verbose, seed=seed, device=device,
            _init_setup_model=_init_setup_model, probe=probe, probe_every=probe_every,
        )  # fmt: skip
        kwargs.update({k: v for k, v in from_set.items() if v is not None})
        self._init_exploration(policy, env, defaults, epsilon_greedy, exploration_steps, kwargs)

    def _init_exploration(
        self,
        policy: Any,
        env: Any,
        defaults: str,
        epsilon_greedy: bool | None,
        exploration_steps: int | None,
        kwargs: dict[str, Any],
    ) -> None:
        """The work of ``__init__`` on its arguments, the given ones in ``kwargs``."""
        explicit = {
            k: v for k, v in (("epsilon_greedy", epsilon_greedy), ("exploration_steps", exploration_steps)) if v is not None
        }
        kwargs.update(explicit)
        policy, self.variant_name = self.choose_variant(policy, kwargs, self.policy_base)
        epsilon_greedy, exploration_steps = kwargs.pop("epsilon_greedy", None), kwargs.pop("exploration_steps", None)
        cls = validation.policy_class(policy, self.policy_aliases, self.policy_base)
        name = f"saac.{type(self).__name__}"
        self.defaults = validation.choice("defaults", defaults, tuple(self.DEFAULT_SETS))
        if env is not None:
            env = maybe_make_env(env, kwargs.get("verbose", 0))
            if not isinstance(env.action_space, spaces.Discrete):
                raise ValueError(
                    f"the env's action_space must be a gymnasium.spaces.Discrete for {name} (one Q-value per action), "
                    f"got {env.action_space}; for continuous actions use saac.DDPG or saac.TD3"
                )
        explores = bool(getattr(cls, "explores", False))
        self.epsilon_greedy = validation.boolean("epsilon_greedy", not explores if epsilon_greedy is None else epsilon_greedy)
        given = [k for k in EPSILON_SETTINGS if k in kwargs or (k == "exploration_steps" and exploration_steps is not None)]
        if not self.epsilon_greedy and given:
            variant = self.variant_name or (policy if isinstance(policy, str) else cls.__name__)
            raise ValueError(
                f"{', '.join(given)} would be ignored: {variant!r} acts without epsilon-greedy (epsilon 0"
                f"{', its noise explores' if explores else ''}); pass epsilon_greedy=True to add epsilon-greedy "
                f"{'on top of the noise ' if explores else ''}with these settings, or leave them out"
            )
        if exploration_steps is not None and "exploration_fraction" in kwargs:
            raise ValueError(
                "give exploration_steps (env steps of annealing after learning_starts) or exploration_fraction "
                "(a fraction of the learn() budget), not both"
            )
        if kwargs.get("policy_kwargs") is not None:
            kwargs["policy_kwargs"] = dict(kwargs["policy_kwargs"])
        chosen = self.DEFAULT_SETS[self.defaults]
        if chosen is not None:
            kwargs, exploration_steps = minatar_arguments(kwargs, exploration_steps, self.epsilon_greedy, chosen)
        if not self.epsilon_greedy:
            kwargs.update(exploration_initial_eps=0.0, exploration_final_eps=0.0)
        self.exploration_steps = validation.optional_integer(
            "exploration_steps (env steps of epsilon's annealing after learning_starts)", exploration_steps, low=1
        )
        super().__init__(policy, env, **kwargs)  # type: ignore[call-arg]

    def _on_step(self) -> None:
        super()._on_step()  # type: ignore[misc]  # SB3's: the target network, then its schedule
        if self.exploration_steps is not None:  # MinAtar's (and Mnih et al.'s) schedule in env steps
            done = min(max((self.num_timesteps - self.learning_starts) / self.exploration_steps, 0.0), 1.0)
            self.exploration_rate = self.exploration_initial_eps + done * (
                self.exploration_final_eps - self.exploration_initial_eps
            )
            self.logger.record("rollout/exploration_rate", self.exploration_rate)


def minatar_arguments(
    kwargs: dict[str, Any], exploration_steps: int | None, epsilon_greedy: bool, settings: Any = MINATAR_DQN
) -> tuple[dict[str, Any], int | None]:
    """``kwargs`` (and ``exploration_steps``) with a MinAtar DQN settings set's values where they
    are not given: MinAtar's own (:data:`MINATAR_DQN`) or Revisiting Rainbow's
    (:data:`~saac.defaults.REVISITING_RAINBOW_DQN`), its optimizer included."""
    c = settings
    out = {**c.algorithm_kwargs()}
    if epsilon_greedy:
        out.update(exploration_initial_eps=c.exploration_initial_eps, exploration_final_eps=c.exploration_final_eps)
        if exploration_steps is None and "exploration_fraction" not in kwargs:
            exploration_steps = c.exploration_steps
    out.update(kwargs)
    policy_kwargs = dict(kwargs.get("policy_kwargs") or {})
    if "optimizer_class" not in policy_kwargs:  # the set's optimizer, unless another one is given
        optimizer_class, optimizer_kwargs = c.optimizer()
        policy_kwargs.update(optimizer_class=optimizer_class, optimizer_kwargs=optimizer_kwargs)
    out["policy_kwargs"] = policy_kwargs
    return out, exploration_steps


class DQN(QExplorationMixin, LiveProbeMixin, SB3DQN):
    """Deep Q-network (Mnih et al. 2015; SB3's DQN) with the choice of exploration noise SB3's
    actor-critics have in saac:

    ============  ==============================================  ================================
    variant       Q-network                                       exploration by default
    ============  ==============================================  ================================
    ``"SA-DQN"``  the SA layer as its last hidden layer: ``z =     the activations only (epsilon 0)
                  mu + sigma * eps`` sampled for each action
    ``"NN-DQN"``  NoisyNet-DQN (Fortunato et al. 2018): every      the noise only (epsilon 0)
                  fully connected layer factorised-noisy, sigma0
                  0.5, new noise per acting step and per network
                  in each update
    ``"DQN"``     the SA layer's shapes with ``z = mu``            epsilon-greedy (SB3's: 1 -> 0.05
                                                                  over 10% of the budget)
    ============  ==============================================  ================================

    SA-DQN's update reads ``z = mu`` in the online and the target network (the policy's
    ``update_activations="map"``; ``"online"`` / ``"both"`` sample there instead): the reasons are
    in :class:`saac.policies.dqn.StochasticQPolicy`. ``predict(deterministic=True)`` is MAP (the
    mean weights for NN-DQN; the policy's ``inference`` can make it ``"sample"`` or ``"vote"``);
    ``predict(deterministic=False)`` acts as in training (epsilon-greedy where it is on, then the
    policy's noise). Replay, the target network, callbacks, the logger, save / load and
    ``progress_bar`` are SB3's.

    :param policy: a variant name (``DQN.VARIANTS``: ``"DQN"``, ``"SA-DQN"``, ``"NN-DQN"``) or a
        ``DQNPolicy`` subclass (``saac.policies.dqn``'s, or SB3's own ``MlpPolicy``).
    :param defaults: what fills the arguments not given: ``"sb3"`` (SB3's DQN defaults) or
        ``"minatar"`` (MinAtar's ``examples/dqn.py``: centered RMSprop lr 2.5e-4, alpha 0.95,
        momentum 0.95, eps 0.01; replay 100k, batch 32, one update per env step, the target
        copied every 1000 steps, 5000 random steps first, epsilon 1 -> 0.1 over the next 100k
        steps, gamma 0.99, no gradient clipping; ``saac.algos.dqn.settings.MINATAR_DQN``) or
        ``"revisiting_rainbow"`` (Obando-Ceron & Castro 2021's MinAtar DQN: Adam lr 2.5e-4, eps
        3.125e-4, an update every 4 steps, the target copied every 1000 steps, 1000 random steps,
        epsilon 1 -> 0.01 over the next 250k; ``saac.defaults.REVISITING_RAINBOW_DQN``). Given
        arguments and ``policy_kwargs`` entries win.
    :param epsilon_greedy: whether ``predict(deterministic=False)`` takes a random action with the
        exploration rate; default: on for ``"DQN"`` (and SB3's policies), off (epsilon 0) for
        the noise variants, which then refuse the epsilon settings (they would be ignored).
        True adds epsilon-greedy on top of a noise variant's noise.
    :param exploration_steps: anneal epsilon from ``exploration_initial_eps`` to
        ``exploration_final_eps`` over this many env steps after ``learning_starts`` (then hold
        it), as MinAtar and Mnih et al. do; None: SB3's ``exploration_fraction`` of the budget of
        ``learn()``. Not both.
    :param dict policy_kwargs: the policy's (``StochasticQPolicy``'s ``stochastic``, ``sigma`` /
        ``neg_log_var``, ``update_activations``, ``inference``, ``net_arch``; ``NoisyQPolicy``'s
        ``sigma0``, ``factorised``); settings a variant cannot use raise ValueError.
    :param bool probe: with a ``tensorboard_log``, log the ``saac/`` scalars (``saac/q_variance``,
        ``saac/policy_disagreement`` over 5 draws of the noise; ``saac.callbacks``); False: off.
    :param int probe_every: iterations (rollout + gradient steps) between probes (default 1000).
    Other arguments as ``stable_baselines3.DQN``, by keyword.
    """

    probe_every_default: ClassVar[int] = 1000

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        **SB3DQN.policy_aliases,
        **{v.policy.__name__: v.policy for v in DQN_FAMILY},
    }
    variants: ClassVar[Variants] = DQN_FAMILY
    DEFAULT_SETS: ClassVar[dict[str, Hyperparams | None]] = {
        "sb3": None, "minatar": MINATAR_DQN, "revisiting_rainbow": REVISITING_RAINBOW_DQN,
    }  # fmt: skip
    policy_base: ClassVar[type[BasePolicy]] = DQNPolicy


__all__ = ["DQN", "EPSILON_SETTINGS", "QExplorationMixin", "minatar_arguments"]
