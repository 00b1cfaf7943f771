"""Live TensorBoard scalars of the stochastic units (paper section 5.4, Fig. 3-5), while training.

:class:`ActivationProbe` keeps a fixed probe batch of the first observations training sees
and, every ``probe_every`` iterations (one rollout and the update after it), logs under ``saac/``:

- ``saac/value_variance`` (and ``_max``): the sample variance of ``V(s)`` over 5 activation
  samples, ``sigma_v^2 = 1/(N-1) sum_i (f_V(k, z)_i - mean f_V)^2``, averaged (maximised) over the
  probe states: Fig. 4-5's quantity, live. The DDPG family has no V head: ``saac/q_variance`` is
  the variance of ``Q_1(s, pi(s))`` over 5 sampled actor activations instead, and for the DQN
  family (``saac.DQN``, ``saac.QRDQN``) the variance of ``max_a Q(s, a)`` over 5 draws of the
  Q-network's noise (SA-DQN's activations, NN-DQN's weights; ``saac/q_variance_max`` too);
- ``saac/policy_disagreement``: the fraction of probe states where the greedy actions of 5
  sampled policies are not all the same (Fig. 3's quantity); ``saac/action_std`` for Box actions
  (the std of the 5 sampled mean actions, averaged over states and action dimensions);
- ``saac/behaviour_action_std`` (the DDPG family): how much the behaviour actions vary at a
  state, over 5 independent draws of all the exploration (sampled activations, a perturbed
  actor, the action noise from its stationary distribution; ``saac.eval.exploration``):
  ``sqrt(mean variance)`` over states and action dimensions;
- ``saac/hp_sigma_mean`` / ``_min`` / ``_max``: HPA3C's learned ``sigma_t(h) = exp(log var_t / 2)``
  on the probe states, over states and units (models with a ``HierarchicalPriorActivation``);
- ``saac/noisy_sigma_abs_mean``: NoisyNet's mean ``|sigma|`` over the weights and biases of
  every ``NoisyLinear`` (NN-A3C, NN-ACER, ``NoisyNetPolicy``).

The samples come from torch's generator, whose state (CPU and CUDA) is saved before the probe
and restored after it, together with the noise the units remember (``last_eps``, ...): training
with and without the probe gives the same parameters, bit for bit. Nothing switches the
policy's training mode (which would redraw NoisyNet's noise).

Every saac algorithm adds the probe by itself when its logger writes TensorBoard (a
``tensorboard_log``): :class:`LiveProbeMixin` in its bases, with the settings ``probe``
(``False`` opts out) and ``probe_every``. An algorithm outside saac calls
:func:`with_activation_probe` on its callback.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, ClassVar, NamedTuple

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback
from stable_baselines3.common.distributions import CategoricalDistribution
from stable_baselines3.common.logger import TensorBoardOutputFormat
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import MaybeCallback
from torch import nn

from saac import validation
from saac.eval.exploration import behaviour_action_std
from saac.eval.inference import QSamplingPolicy, SamplingPolicy, sampled_values
from saac.nn import HierarchicalPriorActivation, NoisyLinear
from saac.randomness import untouched_randomness

PROBE_SAMPLES = 5
"""Activation samples per probe state (the paper's N = 5, section 5.4)."""
PROBE_SIZE = 64
"""States in the probe batch."""
PROBE_EVERY = 100
"""Default iterations between probes (SB3 A2C's ``log_interval``); each algorithm may set its own."""


class ProbeBatch(NamedTuple):
    """The probe states: observations, and for recurrent models the state each was acted on
    from and whether it began an episode (None for feed-forward models)."""

    obs: np.ndarray
    state: tuple[torch.Tensor, ...] | None
    episode_start: np.ndarray | None


@contextmanager
def _sa_inputs(policy: nn.Module) -> Iterator[list[tuple[HierarchicalPriorActivation, torch.Tensor]]]:
    """Records the input ``h`` of every HPA3C layer called inside the block."""
    seen: list[tuple[HierarchicalPriorActivation, torch.Tensor]] = []
    hooks = [
        m.register_forward_pre_hook(lambda mod, args: seen.append((mod, args[0])))
        for m in policy.modules()
        if isinstance(m, HierarchicalPriorActivation)
    ]
    try:
        yield seen
    finally:
        for h in hooks:
            h.remove()


def hp_sigma(layer: HierarchicalPriorActivation, h: torch.Tensor) -> torch.Tensor:
    """HPA3C's learned std ``sigma_t = exp(log var_t / 2)``, ``log var_t = clamp(W_v h + b_v)``."""
    return torch.exp(0.5 * layer.logvar(h).clamp(*layer.logvar_range))


def noisy_sigma_abs_mean(policy: nn.Module) -> float | None:
    """NoisyNet's mean ``|sigma|`` over every ``NoisyLinear`` weight and bias, or None without one."""
    sigmas = [p.detach().abs().flatten() for m in policy.modules() if isinstance(m, NoisyLinear) for p in (m.sigma_w, m.sigma_b)]
    return float(torch.cat(sigmas).mean()) if sigmas else None


def probe_scalars(
    policy: Any, batch: ProbeBatch, n: int = PROBE_SAMPLES, action_noise: ActionNoise | None = None
) -> dict[str, float]:
    """The ``saac/`` scalars of ``policy`` on ``batch`` (see the module docstring); computed
    without gradients, without touching training randomness. ``action_noise``: the algorithm's
    (the DDPG family's behaviour actions carry it)."""
    out: dict[str, float] = {}
    obs_t, _ = policy.obs_to_tensor(batch.obs)
    with torch.no_grad(), untouched_randomness(policy), _sa_inputs(policy) as inputs:
        actor = getattr(policy, "actor", None)
        if actor is not None and hasattr(actor, "sample_actions") and hasattr(policy, "critic"):  # the DDPG family
            actions = actor.sample_actions(obs_t, n)  # (n, B, A)
            b = actions.shape[1]
            q = policy.critic.q1_forward(obs_t.repeat(n, *([1] * (obs_t.dim() - 1))), actions.reshape(n * b, -1))
            out["saac/q_variance"] = float(q.reshape(n, b).var(0, unbiased=True).mean())
            out["saac/action_std"] = float(actions.std(0, unbiased=True).mean())
            if hasattr(policy, "behaviour_samples"):
                rng = np.random.default_rng(0)  # not numpy's global generator, which SB3's action noise draws from
                out["saac/behaviour_action_std"] = behaviour_action_std(policy, obs_t, action_noise, n, rng)
        elif isinstance(policy, QSamplingPolicy):  # the DQN family: V(s) = max_a Q(s, a) over draws of its noise
            q = policy.sample_q_values(obs_t, n)  # (n, B, A)
            var = q.max(-1).values.var(0, unbiased=True)
            out["saac/q_variance"], out["saac/q_variance_max"] = float(var.mean()), float(var.max())
            greedy = q.argmax(-1)
            out["saac/policy_disagreement"] = float((greedy != greedy[0]).any(0).float().mean())
        elif isinstance(policy, SamplingPolicy):
            state: dict[str, Any] = {}
            if batch.state is not None:
                state = {"state": batch.state, "episode_start": batch.episode_start}
            latents = policy.sample_latents(obs_t, n, **state)  # (n, B, width)
            var = sampled_values(policy, latents).var(0, unbiased=True)
            out["saac/value_variance"], out["saac/value_variance_max"] = float(var.mean()), float(var.max())
            head = torch.stack([policy.action_net(latent) for latent in latents])  # (n, B, A)
            if isinstance(policy.action_dist, CategoricalDistribution):
                greedy = head.argmax(-1)
                out["saac/policy_disagreement"] = float((greedy != greedy[0]).any(0).float().mean())
            else:
                out["saac/action_std"] = float(head.std(0, unbiased=True).mean())
        sigmas = [hp_sigma(layer, h).flatten() for layer, h in inputs]
    if sigmas:
        s = torch.cat(sigmas)
        out.update(
            {"saac/hp_sigma_mean": float(s.mean()), "saac/hp_sigma_min": float(s.min()), "saac/hp_sigma_max": float(s.max())}
        )
    noisy = noisy_sigma_abs_mean(policy)
    if noisy is not None:
        out["saac/noisy_sigma_abs_mean"] = noisy
    return out


class ActivationProbe(BaseCallback):
    """Logs the ``saac/`` scalars of the module docstring every ``probe_every`` iterations on a
    fixed probe batch: the first ``probe_size`` observations of training (all envs of the first
    steps), with the recurrent state each was acted on from. Written straight to the logger's
    TensorBoard output at ``num_timesteps`` (SB3's other outputs then get them at their next dump).

    :param probe_every: iterations (a rollout and the update after it) between probes; the
        first probe follows the rollout that fills the batch.
    :param probe_size: states in the probe batch.
    :param n_samples: activation samples per state (the paper's 5).
    """

    def __init__(self, probe_every: int = PROBE_EVERY, probe_size: int = PROBE_SIZE, n_samples: int = PROBE_SAMPLES) -> None:
        super().__init__()
        self.probe_every = validation.integer("probe_every", probe_every, low=1)
        self.probe_size = validation.integer("probe_size", probe_size, low=1)
        self.n_samples = validation.integer("n_samples", n_samples, low=2)
        self.batch: ProbeBatch | None = None
        self._rows: list[tuple[np.ndarray, tuple[torch.Tensor, ...] | None, np.ndarray | None]] = []
        self._have = 0
        self._iterations = 0
        self._next = 1
        self.last_scalars: dict[str, float] = {}

    def _on_step(self) -> bool:
        if self.batch is None:
            self._collect()
        return True

    def reads_model(self, event: str) -> bool:
        """Whether ``event`` reads the policy (``saac.group``'s question): only the rollout end
        that probes."""
        return event == "on_rollout_end" and self.batch is not None and self._iterations + 1 >= self._next

    def _collect(self) -> None:
        obs = getattr(self.model, "_last_obs", None)
        if not isinstance(obs, np.ndarray):  # Dict observations are not probed
            return
        take = min(obs.shape[0], self.probe_size - self._have)
        state: tuple[torch.Tensor, ...] | None = getattr(self.model, "_last_state", None)  # the recurrent families'
        starts = np.asarray(getattr(self.model, "_last_episode_starts", np.zeros(obs.shape[0])), np.float32)
        rows = None if state is None else tuple(t[:take].detach().clone() for t in state)
        self._rows.append((obs[:take].copy(), rows, starts[:take].copy()))
        self._have += take
        if self._have < self.probe_size:
            return
        joined = None
        if state is not None:  # the same NamedTuple (RecurrentState, ACERState) over the probe rows
            joined = type(state)(*(torch.cat(column) for column in zip(*(r[1] for r in self._rows if r[1] is not None))))
        self.batch = ProbeBatch(
            np.concatenate([r[0] for r in self._rows]),
            joined,
            None if joined is None else np.concatenate([r[2] for r in self._rows if r[2] is not None]),
        )
        self._rows = []

    def _on_rollout_end(self) -> None:
        self._iterations += 1
        if self.batch is None or self._iterations < self._next:
            return
        self._next = self._iterations + self.probe_every
        self.last_scalars = probe_scalars(
            self.model.policy, self.batch, self.n_samples, getattr(self.model, "action_noise", None)
        )
        writers = [f.writer for f in self.logger.output_formats if isinstance(f, TensorBoardOutputFormat)]
        for key, value in self.last_scalars.items():
            if writers:
                for w in writers:
                    w.add_scalar(key, value, self.num_timesteps)
            else:
                self.logger.record(key, value)
        for w in writers:
            w.flush()


def _has_tensorboard(model: Any) -> bool:
    return any(isinstance(f, TensorBoardOutputFormat) for f in model.logger.output_formats)


def with_activation_probe(model: Any, callback: MaybeCallback) -> MaybeCallback:
    """``callback`` plus an :class:`ActivationProbe` where the model's logger writes TensorBoard,
    its ``probe`` setting is on (default) and the callback has no probe of its own; the probe
    runs every ``model.probe_every`` iterations (default :data:`PROBE_EVERY`). Call it on the
    callback before SB3's ``_init_callback`` (the logger must be configured)."""
    if not getattr(model, "probe", True) or not _has_tensorboard(model):
        return callback
    given = callback if isinstance(callback, list) else [] if callback is None else [callback]
    given = [c if isinstance(c, BaseCallback) else ConvertCallback(c) for c in given]  # as SB3 converts a function
    if any(isinstance(c, ActivationProbe) for c in _flattened(given)):
        return callback
    return [*given, ActivationProbe(getattr(model, "probe_every", None) or PROBE_EVERY)]


def _flattened(callbacks: list[BaseCallback]) -> Iterator[BaseCallback]:
    for c in callbacks:
        yield c
        if isinstance(c, CallbackList):
            yield from _flattened(c.callbacks)


class LiveProbeMixin:
    """For saac's algorithms (before the SB3 class in the bases): the :class:`ActivationProbe` joins the
    callbacks of ``learn`` when the logger writes TensorBoard.

    :param probe: log the ``saac/`` scalars to TensorBoard (False: off).
    :param probe_every: iterations between probes (default: the algorithm's ``probe_every_default``).
    """

    probe_every_default: ClassVar[int] = PROBE_EVERY

    def __init__(self, *args: Any, probe: bool = True, probe_every: int | None = None, **kwargs: Any) -> None:
        self.probe = validation.boolean("probe", probe)
        self.probe_every = validation.integer(
            "probe_every", self.probe_every_default if probe_every is None else probe_every, low=1
        )
        super().__init__(*args, **kwargs)

    def _init_callback(self, callback: MaybeCallback, progress_bar: bool = False) -> BaseCallback:
        return super()._init_callback(with_activation_probe(self, callback), progress_bar)  # type: ignore[misc]


__all__ = [
    "PROBE_EVERY",
    "PROBE_SAMPLES",
    "PROBE_SIZE",
    "ActivationProbe",
    "LiveProbeMixin",
    "ProbeBatch",
    "hp_sigma",
    "noisy_sigma_abs_mean",
    "probe_scalars",
    "untouched_randomness",
    "with_activation_probe",
]
