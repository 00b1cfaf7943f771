"""The demo: the deterministic twin, SA and NoisyNet A2C trained side by side on a quick task.

    python -m saac.demo                       # CartPole-v1, 3 seeds, 80k steps each
    python -m saac.demo --env Acrobot-v1 --timesteps 200000 --seeds 3

Each model is ``saac.A2C`` with the same trunk and hyperparameters; only the shared layer
differs (``stochastic="none"``, ``"half"``, NoisyNet heads). Returns are greedy (MAP, mean
weights for NoisyNet) over 20 evaluation episodes on seeds never used in training.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

import saac
from saac.cli import parse_dataclass_args

MODELS: dict[str, tuple[str, dict]] = {
    "A2C (deterministic twin)": ("StochasticActPolicy", {"stochastic": "none"}),
    "SA-A2C (half stochastic)": ("StochasticActPolicy", {"stochastic": "half"}),
    "NoisyNet-A2C": ("NoisyNetPolicy", {}),
}


@dataclass
class Args:
    env: str = "CartPole-v1"
    """Gymnasium id of the task."""
    timesteps: int = 80_000
    """training steps per model and seed."""
    seeds: int = 3
    """training runs per model."""
    n_envs: int = 8
    """parallel environments per run."""
    eval_episodes: int = 20
    """greedy evaluation episodes per run."""


def run(args: Args) -> dict[str, list[float]]:
    scores: dict[str, list[float]] = {name: [] for name in MODELS}
    for name, (policy, kwargs) in MODELS.items():
        for seed in range(args.seeds):
            env = make_vec_env(args.env, n_envs=args.n_envs, seed=seed)
            model = saac.A2C(policy, env, seed=seed, n_steps=8, learning_rate=1e-3, ent_coef=0.0, policy_kwargs={"latent_dim": 64, **kwargs})
            t = time.perf_counter()
            model.learn(args.timesteps)
            dt = time.perf_counter() - t
            eval_env = Monitor(gym.make(args.env))
            eval_env.reset(seed=10_000 + seed)  # test seeds apart from the training seeds
            mean, _ = evaluate_policy(model, eval_env, n_eval_episodes=args.eval_episodes, deterministic=True)
            scores[name].append(float(mean))
            print(f"  {name:<26} seed {seed}: return {mean:8.1f}  ({args.timesteps / dt:,.0f} steps/s)", flush=True)
    return scores


def main() -> None:
    args = parse_dataclass_args(Args, __doc__.splitlines()[0])
    print(f"Training on {args.env}: {args.seeds} seed(s) x {args.timesteps:,} steps per model")
    scores = run(args)
    print(f"\n{'model':<28} {'mean return':>12} {'std':>8} {'best run':>9}   ({args.eval_episodes} greedy episodes per run)")
    for name, s in scores.items():
        print(f"{name:<28} {np.mean(s):>12.1f} {np.std(s):>8.1f} {np.max(s):>9.1f}")


if __name__ == "__main__":
    main()
