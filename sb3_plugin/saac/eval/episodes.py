"""Playing evaluation episodes under the paper's inference schemes (section 5.2, Table 3) and
probing the sampled activations along an episode (Fig. 3, 4, 5)."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

from saac import validation
from saac.eval.inference import QSamplingPolicy, SamplingPolicy, mean_weights, sampled_heads, sampled_values


@dataclass(frozen=True)
class Scheme:
    """An inference scheme of Table 3: ``map`` (z = mu), ``sample`` (one sampled activation,
    greedy action) or ``vote<N>`` (majority over N sampled activations)."""

    name: str
    inference: str
    n_votes: int

    @property
    def label(self) -> str:
        """Table 3's row name: MAP, 1, 5, 50."""
        return {"map": "MAP", "sample": "1"}.get(self.inference, str(self.n_votes))


def parse_scheme(name: str) -> Scheme:
    if name == "map":
        return Scheme(name, "map", 1)
    if name in ("sample", "sample1", "vote1"):
        return Scheme(name, "sample", 1)
    m = re.fullmatch(r"vote(\d+)", name)
    if m and int(m.group(1)) >= 2:
        return Scheme(name, "vote", int(m.group(1)))
    raise ValueError(f"inference scheme must be 'map', 'sample' or 'vote<N>' with N >= 2 (e.g. 'vote5'), got {name!r}")


@runtime_checkable
class SelectablePolicy(Protocol):
    """A saac policy whose ``predict(deterministic=True)`` follows ``inference`` / ``n_votes``
    (every saac policy family, the DDPG actors included)."""

    inference: str
    n_votes: int


@runtime_checkable
class RecurrentSamplingPolicy(SamplingPolicy, Protocol):
    """A sampling policy with a recurrent state (``initial_state(n)``), predicted as
    sb3-contrib's RecurrentPPO: ``predict(obs, state, episode_start, deterministic)``."""

    def initial_state(self, n_envs: int) -> Any: ...


def _policy(model: Any) -> SamplingPolicy | QSamplingPolicy:
    policy = getattr(model, "policy", model)
    if not isinstance(policy, (SamplingPolicy, QSamplingPolicy)):
        raise TypeError(
            "needs a saac policy with a value head (StochasticActPolicy or RecurrentStochasticPolicy) or a Q-network "
            f"(the DQN family), got {type(policy).__name__}"
        )
    return policy


@contextmanager
def inference_scheme(model: Any, scheme: Scheme | str) -> Iterator[None]:
    """Temporarily make ``predict(deterministic=True)`` follow ``scheme``; any SB3 model plays
    ``"map"`` (its own greedy action)."""
    s = parse_scheme(scheme) if isinstance(scheme, str) else scheme
    policy = getattr(model, "policy", model)
    if not isinstance(policy, SelectablePolicy):
        if s.inference != "map":
            raise TypeError(f"scheme {s.name!r} needs a saac policy with sampled activations, got {type(policy).__name__}")
        yield
        return
    old = policy.inference, policy.n_votes
    policy.inference, policy.n_votes = s.inference, max(s.n_votes, 1)
    try:
        yield
    finally:
        policy.inference, policy.n_votes = old


def _env_action(action: np.ndarray, space: gym.Space) -> Any:
    return int(action) if isinstance(space, spaces.Discrete) else action


def play(
    model: Any, env: gym.Env, seed: int, n_episodes: int = 1, scheme: Scheme | str = "map", max_steps: int | None = None
) -> list[float]:
    """Returns of ``n_episodes`` greedy episodes; the first reset takes ``seed``, the next ones
    continue its stream, so the same seed always plays the same episodes for the same policy.
    NoisyNet models act with their mean weights (the NoisyNet protocol). ``max_steps`` cuts
    an episode (its return so far counts)."""
    validation.integer("n_episodes", n_episodes, low=1)
    returns = []
    with inference_scheme(model, scheme):
        for ep in range(n_episodes):
            obs, _ = env.reset(seed=seed if ep == 0 else None)
            state, start, total, steps = None, np.ones(1, dtype=bool), 0.0, 0
            while True:
                action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
                start = np.zeros(1, dtype=bool)
                obs, reward, terminated, truncated, _ = env.step(_env_action(action, env.action_space))
                total += float(reward)
                steps += 1
                if terminated or truncated or (max_steps is not None and steps >= max_steps):
                    break
            returns.append(total)
    return returns


@dataclass
class Probe:
    """One greedy episode with ``n`` activation samples drawn at every step (section 5.4):
    ``values[t, i] = f_V(k_t, z_t^i)``, ``votes[t, i]`` the greedy action of sample i
    (Discrete spaces), ``actions[t]`` the action taken, ``obs`` the observations kept (all by
    default, in step order)."""

    values: np.ndarray
    votes: np.ndarray | None
    actions: np.ndarray
    rewards: np.ndarray
    obs: np.ndarray

    @property
    def variance(self) -> np.ndarray:
        """``sigma_v^2`` per step, the sample variance over the n values (ddof 1, section 5.4)."""
        return self.values.var(axis=1, ddof=1)


def probe(model: Any, env: gym.Env, seed: int, n_samples: int = 5, max_steps: int = 700, scheme: Scheme | str = "map",
          keep_obs: Callable[[int], bool] | None = None) -> Probe:  # fmt: skip
    """Plays one episode from ``seed`` greedily under ``scheme`` (mean weights for NoisyNet) and
    draws ``n_samples`` activations at each of its first ``max_steps`` steps. ``keep_obs(t)``
    says which observations to keep (default: all), so long image episodes stay small."""
    validation.integer("n_samples (a variance needs two samples)", n_samples, low=2)
    policy = _policy(model)
    policy.set_training_mode(False)  # type: ignore[union-attr]
    recurrent = isinstance(policy, RecurrentSamplingPolicy)
    discrete = isinstance(env.action_space, spaces.Discrete)
    values, votes, rewards, observations = [], [], [], []
    actions: list[np.ndarray] = []
    with inference_scheme(model, scheme), mean_weights(policy), torch.no_grad():  # type: ignore[arg-type]
        obs, _ = env.reset(seed=seed)
        state: Any = None
        start = np.ones(1, dtype=bool)
        for _ in range(max_steps):
            obs_t, _ = policy.obs_to_tensor(obs)  # type: ignore[union-attr]
            if isinstance(policy, QSamplingPolicy):  # the DQN family: V = max_a Q, votes = argmax_a Q
                sampled, q = sampled_heads(policy, obs_t, n_samples)
                action, _ = policy.predict(obs, deterministic=True)  # type: ignore[attr-defined]
                values.append(sampled.reshape(n_samples).cpu().numpy())
                votes.append(q.reshape(n_samples, -1).argmax(-1).cpu().numpy())
            else:
                if recurrent:
                    latents = policy.sample_latents(obs_t, n_samples, state, start)
                    action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)  # type: ignore[attr-defined]
                else:
                    latents = policy.sample_latents(obs_t, n_samples)
                    action, _ = policy.predict(obs, deterministic=True)  # type: ignore[attr-defined]
                values.append(sampled_values(policy, latents).reshape(n_samples).cpu().numpy())
                if discrete:
                    votes.append(policy.action_net(latents).reshape(n_samples, -1).argmax(-1).cpu().numpy())
            start = np.zeros(1, dtype=bool)
            act = np.asarray(action).reshape(env.action_space.shape or ())
            if keep_obs is None or keep_obs(len(actions)):
                observations.append(np.asarray(obs))
            obs, reward, terminated, truncated, _ = env.step(_env_action(act, env.action_space))
            actions.append(act)
            rewards.append(float(reward))
            if terminated or truncated:
                break
    return Probe(
        np.asarray(values, np.float64), np.asarray(votes, np.int64) if discrete else None,
        np.asarray(actions), np.asarray(rewards, np.float64), np.asarray(observations),
    )  # fmt: skip
