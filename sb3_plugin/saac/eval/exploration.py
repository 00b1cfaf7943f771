"""How much a model explores.

The DQN family's measure, :func:`greedy_disagreement`: how often the behaviour action
(epsilon-greedy where it is on, then the Q-network's own noise) differs from the greedy action
along a greedy episode.

The DDPG family's: the spread of its behaviour actions at fixed states.

A behaviour action is the policy's own noisy action (sampled activations for SDDPG, a perturbed
actor for PN-DDPG, the MAP action for DDPG) plus the algorithm's action noise, clipped to
[-1, 1] as SB3's ``_sample_action`` clips it. :func:`behaviour_action_std` draws ``n``
independent ones per state: the policy's noise anew each time (``policy.behaviour_samples``) and
the action noise from its stationary distribution (:func:`stationary_noise`), so a temporally
correlated process (Ornstein-Uhlenbeck) counts with the spread it settles to, not with the state
it happens to be in.
"""

from __future__ import annotations

import copy
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.noise import (
    ActionNoise,
    NormalActionNoise,
    OrnsteinUhlenbeckActionNoise,
    VectorizedActionNoise,
)

from saac import validation
from saac.eval.episodes import inference_scheme
from saac.randomness import untouched_randomness

BEHAVIOUR_SAMPLES = 32
"""Independent exploration draws per state in the protocol's and the algorithms' measurement."""


def ou_stationary_std(noise: OrnsteinUhlenbeckActionNoise) -> np.ndarray:
    """The stationary std of SB3's OU recursion ``x' = x + theta (mu - x) dt + sigma sqrt(dt) N``:
    ``sigma sqrt(dt / (1 - (1 - theta dt)^2))`` (theta 0.15, sigma 0.2: 0.365 at dt 1e-2, 0.380 at dt 1)."""
    a = 1.0 - noise._theta * noise._dt
    if not abs(a) < 1.0:
        raise ValueError(f"the OU noise has no stationary distribution (theta * dt must be in (0, 2)), got {1.0 - a!r}")
    return np.asarray(noise._sigma, dtype=np.float64) * np.sqrt(noise._dt / (1.0 - a * a))


def stationary_noise(noise: ActionNoise, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` independent draws of ``noise``'s stationary distribution, ``(n, action_dim)``: Gaussian
    noise as it is, OU noise from its stationary Gaussian, a ``VectorizedActionNoise`` from its
    first env's; any other noise by the next ``n`` calls of a copy of it (its own state untouched)."""
    validation.integer("n", n, low=1)
    if isinstance(noise, VectorizedActionNoise):
        noise = noise.noises[0]
    if isinstance(noise, NormalActionNoise):
        mu, std = np.asarray(noise._mu, np.float64), np.asarray(noise._sigma, np.float64)
    elif isinstance(noise, OrnsteinUhlenbeckActionNoise):
        mu, std = np.asarray(noise._mu, np.float64), ou_stationary_std(noise)
    else:
        twin = copy.deepcopy(noise)
        return np.stack([np.asarray(twin(), np.float64) for _ in range(n)])
    return mu + std * rng.standard_normal((n, *mu.shape))


def behaviour_actions(policy: Any, obs: Any, action_noise: ActionNoise | None, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` independent behaviour actions per state, ``(n, B, action_dim)`` in [-1, 1] (see the
    module docstring); ``obs`` a batch as the policy takes it. Draws the policy's noise from
    torch's generator: call it under ``saac.randomness.untouched_randomness`` to leave training's
    randomness alone."""
    with torch.no_grad():
        actions = policy.behaviour_samples(obs, n).cpu().numpy().astype(np.float64)
    if action_noise is not None:
        draws = stationary_noise(action_noise, n * actions.shape[1], rng).reshape(actions.shape)
        actions = np.clip(actions + draws, -1.0, 1.0)
    return actions


def behaviour_action_std(
    policy: Any,
    obs: Any,
    action_noise: ActionNoise | None = None,
    n: int = BEHAVIOUR_SAMPLES,
    rng: np.random.Generator | None = None,
) -> float:
    """The spread of the behaviour actions: ``sqrt(mean over states and action dimensions of the
    variance (ddof 1) over n draws)``, in the action space scaled to [-1, 1]. Averaging variances
    (not stds) keeps the number free of the small-sample bias of a std over few draws."""
    validation.integer("n (behaviour actions per state)", n, low=2)
    actions = behaviour_actions(policy, obs, action_noise, n, rng if rng is not None else np.random.default_rng(0))
    return float(np.sqrt(actions.var(axis=0, ddof=1).mean()))


def random_action_states(env: gym.Env, n: int, seed: int) -> np.ndarray:
    """``n`` observations of ``env`` along uniformly random actions from ``seed`` (the env reset
    with it, the action space seeded with it; a new episode after each end): the states the
    behaviour-action std is measured on, the same for every model."""
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    states = []
    for _ in range(n):
        states.append(obs)
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            obs, _ = env.reset()
    return np.stack(states)


def greedy_disagreement(model: Any, env: gym.Env, seed: int, max_steps: int | None = None) -> float:
    """The fraction of the steps of one greedy episode at which ``model``'s behaviour action
    differs from the greedy action: the episode (``env`` reset with ``seed``) takes the MAP
    action ``predict(obs, deterministic=True)`` (mean weights for NoisyNet); at every step the
    behaviour action ``predict(obs, deterministic=False)`` is drawn beside it, as training draws
    it (epsilon-greedy at the model's current ``exploration_rate`` where it is on, then the
    policy's noise). Epsilon-greedy alone gives about ``epsilon (1 - 1 / n_actions)``, a greedy
    Q-network 0. For a non-recurrent model on a Discrete action space; ``max_steps`` cuts the
    episode. Torch's generator, NumPy's global one, the model's action space's and the policy's
    tensors (NoisyNet's noise among them) are as before afterwards, so a measurement during
    training leaves the run's randomness alone."""
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise ValueError(f"greedy_disagreement needs a Discrete action space, got {env.action_space}")
    validation.optional_integer("max_steps", max_steps, low=1)
    policy = model.policy
    tensors = {k: v.detach().clone() for k, v in policy.state_dict().items()}  # NoisyNet's noise buffers among them
    np_state = np.random.get_state()
    space = getattr(model, "action_space", None)
    space_rng = copy.deepcopy(space.np_random.bit_generator.state) if space is not None else None
    differs = steps = 0
    try:
        with untouched_randomness(policy):
            obs, _ = env.reset(seed=seed)
            while True:
                with inference_scheme(model, "map"):
                    greedy, _ = model.predict(obs, deterministic=True)
                behaviour, _ = model.predict(obs, deterministic=False)
                differs += int(int(behaviour) != int(greedy))
                steps += 1
                obs, _, terminated, truncated, _ = env.step(int(greedy))
                if terminated or truncated or (max_steps is not None and steps >= max_steps):
                    break
    finally:
        policy.load_state_dict(tensors)
        np.random.set_state(np_state)
        if space is not None:
            space.np_random.bit_generator.state = space_rng
    return differs / steps


__all__ = [
    "BEHAVIOUR_SAMPLES",
    "behaviour_action_std",
    "behaviour_actions",
    "greedy_disagreement",
    "ou_stationary_std",
    "random_action_states",
    "stationary_noise",
]
