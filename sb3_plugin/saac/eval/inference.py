"""Inference with stochastic activations (paper section 5.2, Table 3; section 5.4).

A trained agent can act on the MAP activation (``z = mu``), on one sampled activation, or by a
majority vote over N sampled activations; the variance of the value head across samples is the
paper's uncertainty signal. Every saac policy family offers ``sample_latents(obs, n_samples)``,
the n activations its heads read, with the trunk (and LSTM) computed once; the functions here
build the schemes on it, so the feed-forward, recurrent and off-policy families share them.
The DQN family's Q-networks offer ``sample_q_values(obs, n_samples)`` instead (the action values
of n draws of their noise, :class:`QSamplingPolicy`). NoisyNet models act with their mean
weights at test (:func:`mean_weights`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, Protocol, runtime_checkable

import numpy as np
import torch
from stable_baselines3.common.distributions import CategoricalDistribution, DiagGaussianDistribution, Distribution
from torch import nn

from saac import validation
from saac.nn import NoisyLinear

INFERENCE_MODES = ("map", "sample", "vote")
"""What ``predict(deterministic=True)`` does: MAP activation, one sample, or a vote."""


@runtime_checkable
class SamplingPolicy(Protocol):
    """A policy whose heads read a (stochastic) activation layer.

    ``sample_latents(obs, n_samples, ...)`` returns ``(n_samples, batch, width)`` activations for
    ``obs`` (recurrent policies also take the recurrent state and episode starts); ``action_net``
    and ``value_net`` map activations to the policy's head output and to V.
    """

    action_net: nn.Module
    value_net: nn.Module
    action_dist: Distribution

    def sample_latents(self, obs: torch.Tensor, n_samples: int, *args: Any, **kwargs: Any) -> torch.Tensor: ...


@runtime_checkable
class QSamplingPolicy(Protocol):
    """A Q-network policy with exploration noise (the DQN family): ``sample_q_values(obs,
    n_samples)`` returns the action values ``(n_samples, batch, actions)`` of ``n_samples``
    independent draws of its noise. Its value is ``V(s) = max_a Q(s, a)``."""

    def sample_q_values(self, obs: torch.Tensor, n_samples: int) -> torch.Tensor: ...


@runtime_checkable
class QActorSamplingPolicy(Protocol):
    """An actor-critic policy with a deterministic critic and a stochastic actor (the DDPG
    family): ``sample_action_values(obs, n_samples)`` returns ``Q(s, pi_z(s))``, ``(n_samples,
    batch)``, for ``n_samples`` independent draws of the actor's activations."""

    def sample_action_values(self, obs: torch.Tensor, n_samples: int) -> torch.Tensor: ...


def vote(head_out: torch.Tensor, action_dist: Distribution) -> torch.Tensor:
    """The majority action over the sampled policies ``head_out`` (``(n, B, A)``, one row of
    logits per sampled activation). Discrete: each sample votes for its greedy action; ties go
    to the highest mean probability. Box: the mean of the sampled mean actions."""
    if head_out.dim() != 3:
        raise ValueError(f"head_out must have shape (n_samples, batch, actions), got {tuple(head_out.shape)}")
    if isinstance(action_dist, CategoricalDistribution):
        n_actions = head_out.shape[-1]
        counts = nn.functional.one_hot(head_out.argmax(-1), n_actions).sum(0).to(head_out.dtype)
        mean_prob = torch.softmax(head_out, -1).mean(0)
        return (counts + 0.5 * mean_prob).argmax(-1)  # a mean probability < 1 only breaks ties
    if isinstance(action_dist, DiagGaussianDistribution):
        return head_out.mean(0)
    raise ValueError(f"voting supports Discrete and Box action spaces, not {type(action_dist).__name__}")


@contextmanager
def mean_weights(policy: nn.Module) -> Iterator[None]:
    """NoisyNet's test protocol: inside the block every ``NoisyLinear`` of ``policy`` uses its mean
    weights; each layer's switch is restored afterwards, even on an error."""
    layers = [m for m in policy.modules() if isinstance(m, NoisyLinear)]
    before = [m.noise_enabled for m in layers]
    for m in layers:
        m.noise_enabled = False
    try:
        yield
    finally:
        for m, on in zip(layers, before):
            m.noise_enabled = on


def sampled_values(policy: SamplingPolicy, latents: torch.Tensor) -> torch.Tensor:
    """``V`` of each sampled activation, ``(n, B)``: one value-head call per sample, so identical
    samples (a deterministic model) give bit-identical values and a variance of exactly 0 (one
    batched GEMM may round rows differently by where they fall in the batch)."""
    return torch.stack([policy.value_net(latent).reshape(latent.shape[0]) for latent in latents])


def _policy_of(model: Any) -> SamplingPolicy | QSamplingPolicy | QActorSamplingPolicy:
    policy = getattr(model, "policy", model)
    if not isinstance(policy, (SamplingPolicy, QSamplingPolicy, QActorSamplingPolicy)):
        raise TypeError(
            f"model must be a saac model or policy with stochastic activations or a noisy Q-network, got {type(policy).__name__}"
        )
    return policy


def sampled_heads(
    policy: SamplingPolicy | QSamplingPolicy, obs: torch.Tensor, n: int, *args: Any, **state: Any
) -> tuple[torch.Tensor, torch.Tensor]:
    """``(values (n, B), head outputs (n, B, A))`` of ``n`` draws of the policy's noise at ``obs``:
    ``V`` and the policy's logits (action means for Box spaces) for an actor-critic, ``max_a Q``
    and the action values ``Q`` for a Q-network (the greedy action of draw ``i`` is the argmax
    of row ``i`` in both). Recurrent policies take their state as their ``sample_latents`` does."""
    if isinstance(policy, QSamplingPolicy):
        q = policy.sample_q_values(obs, n)
        return q.max(dim=-1).values, q
    latents = policy.sample_latents(obs, n, *args, **state)
    return sampled_values(policy, latents), torch.stack([policy.action_net(latent) for latent in latents])


def value_variance(model: Any, obs: np.ndarray | dict[str, np.ndarray], n: int = 5, **state: Any) -> np.ndarray:
    """Sample variance (ddof 1) of ``V(s)`` over ``n`` activation samples per observation,
    section 5.4's uncertainty signal ``sigma_v^2``; the trunk is computed once. One value per
    observation (a scalar for one unbatched observation). Recurrent policies take ``state`` and
    ``episode_start`` keywords as their ``sample_latents`` does. For the DQN family ``V(s) =
    max_a Q(s, a)`` over ``n`` draws of the Q-network's noise (SA-DQN's activations,
    NN-DQN's weights); for the DDPG family ``V(s) = Q(s, pi_z(s))`` over ``n`` draws of the
    actor's activations (SDDPG, SA-TD3; the critic is deterministic)."""
    policy = _policy_of(model)
    validation.integer("n", n, low=2)
    obs_t, vectorized = policy.obs_to_tensor(obs)  # type: ignore[union-attr]
    with torch.no_grad():
        if isinstance(policy, QSamplingPolicy):
            values = policy.sample_q_values(obs_t, n).max(dim=-1).values  # (n, B)
        elif isinstance(policy, QActorSamplingPolicy):
            values = policy.sample_action_values(obs_t, n)  # (n, B)
        else:
            values = sampled_values(policy, policy.sample_latents(obs_t, n, **state))  # (n, B)
        var = values.var(dim=0, unbiased=True).cpu().numpy()
    return var if vectorized else var[0]


__all__ = [
    "INFERENCE_MODES",
    "QActorSamplingPolicy",
    "QSamplingPolicy",
    "SamplingPolicy",
    "mean_weights",
    "sampled_heads",
    "sampled_values",
    "value_variance",
    "vote",
]
