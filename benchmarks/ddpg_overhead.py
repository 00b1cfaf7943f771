"""What the DDPG variants' exploration costs per training step (paper section 4.2), one process,
one table: SDDPG (sampled activations in the behaviour actor) and PN-DDPG (a perturbed LayerNorm
actor, re-perturbed at episode ends, sigma adapted every 50 gradient steps) against the
deterministic twin "DDPG", with SB3's own DDPG as a reference.

A training step is what SB3's ``learn`` does with ``train_freq=1, gradient_steps=1``: one
behaviour action, one env step, one gradient step (critic, actor, targets), plus PN-DDPG's
adaptation every 50th step. The env is a BipedalWalker-sized stand-in (24 observations,
4 actions, negligible step cost) so the ratios measure the algorithms, not the physics.
Rows are timed in interleaved rounds; each keeps its best round, the spread over rounds is
printed. Goals: SDDPG / DDPG <= 1.05, PN-DDPG / DDPG <= 1.15.

    python benchmarks/ddpg_overhead.py --rounds 15 --train-steps 200
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import stable_baselines3 as sb3
import torch
from gymnasium import spaces

import saac
from saac.cli import parse_dataclass_args


@dataclass
class Args:
    obs_dim: int = 24
    """observation width (BipedalWalker's 24)."""
    action_dim: int = 4
    """action width (BipedalWalker's 4)."""
    net_arch: list[int] = field(default_factory=lambda: [400, 300])
    """hidden widths of actor and critic (SB3's DDPG default; the actor's last one is the SA layer)."""
    batch_size: int = 256
    """replay batch per gradient step."""
    episode_steps: int = 400
    """episode length of the stand-in env (PN-DDPG re-perturbs at each end)."""
    warmup: int = 1_000
    """random steps that fill the replay buffer before timing (learning_starts)."""
    train_steps: int = 200
    """training steps per timed round (a multiple of 50 includes PN-DDPG's adaptations evenly)."""
    rounds: int = 15
    """interleaved timing rounds; each row keeps its best (many short rounds ride out a busy machine)."""
    threads: int = 1
    """torch threads (1 gives stable timings on shared machines)."""
    seed: int = 0
    """seed of every model and env."""


class WalkerSizedEnv(gym.Env):
    """Random 24-d observations, 4-d actions in [-1, 1], fixed-length episodes, reward -|a|^2."""

    def __init__(self, obs_dim: int, action_dim: int, episode_steps: int) -> None:
        self.observation_space = spaces.Box(-5.0, 5.0, (obs_dim,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (action_dim,), np.float32)
        self.episode_steps, self.t = episode_steps, 0

    def _obs(self) -> np.ndarray:
        return self.np_random.standard_normal(self.observation_space.shape).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.t += 1
        return self._obs(), -float(np.square(action).sum()), False, self.t >= self.episode_steps, {}


def parse_args() -> Args:
    return parse_dataclass_args(Args, __doc__.splitlines()[0])


def main() -> None:
    args = parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)

    def env() -> WalkerSizedEnv:
        return WalkerSizedEnv(args.obs_dim, args.action_dim, args.episode_steps)

    common = dict(seed=args.seed, learning_starts=args.warmup, batch_size=args.batch_size, buffer_size=100_000, device="cpu")
    kwargs = dict(net_arch=list(args.net_arch))
    models = {
        "SB3 DDPG (MlpPolicy)": sb3.DDPG("MlpPolicy", env(), policy_kwargs=kwargs, **common),
        "DDPG": saac.DDPG("DDPG", env(), policy_kwargs=kwargs, **common),
        "SDDPG": saac.DDPG("SDDPG", env(), policy_kwargs=kwargs, **common),
        "PN-DDPG": saac.DDPG("PN-DDPG", env(), policy_kwargs=kwargs, **common),
        "TD3": saac.TD3("TD3", env(), policy_kwargs=kwargs, **common),
        "SA-TD3": saac.TD3("SA-TD3", env(), policy_kwargs=kwargs, **common),
    }
    for m in models.values():  # fill the buffer, then a first untimed round past learning_starts
        m.learn(args.warmup + args.train_steps)
    times: dict[str, list[float]] = {k: [] for k in models}
    for _ in range(args.rounds):
        for name, m in models.items():
            t = time.perf_counter()
            m.learn(args.train_steps, reset_num_timesteps=False)
            times[name].append((time.perf_counter() - t) / args.train_steps)
    best = {k: min(v) for k, v in times.items()}

    print(f"\nDDPG-family training step (1 action + 1 env step + 1 gradient step), obs {args.obs_dim}, "
          f"actions {args.action_dim}, net_arch {args.net_arch}, batch {args.batch_size}, "
          f"{args.rounds} rounds x {args.train_steps} steps, torch threads {torch.get_num_threads()}")  # fmt: skip
    print(f"{'row':<24} {'best ms':>9} {'median ms':>10} {'spread':>8}")
    for k, v in times.items():
        spread = (max(v) - min(v)) / min(v)
        print(f"{k:<24} {best[k] * 1e3:>9.3f} {statistics.median(v) * 1e3:>10.3f} {spread:>7.1%}")
    print(f"\n{'ratio (best rounds)':<40} {'measured':>9} {'goal':>8}")
    checks = [
        ("SDDPG / DDPG", best["SDDPG"] / best["DDPG"], 1.05),
        ("PN-DDPG / DDPG", best["PN-DDPG"] / best["DDPG"], 1.15),
        ("SA-TD3 / TD3", best["SA-TD3"] / best["TD3"], 1.05),
        ("DDPG (saac twin) / SB3 DDPG", best["DDPG"] / best["SB3 DDPG (MlpPolicy)"], None),
    ]
    for name, value, goal in checks:
        verdict = "reported" if goal is None else ("ok" if value <= goal else "MISSED")
        goal_s = "" if goal is None else f"<= {goal}"
        print(f"{name:<40} {value:>9.3f} {goal_s:>8} {verdict}")
    pn = models["PN-DDPG"].policy
    assert isinstance(pn, saac.ParamNoisePolicy)
    print(f"\nPN-DDPG sigma after {models['PN-DDPG']._n_updates} gradient steps: {pn.param_noise_std:.4f}")


if __name__ == "__main__":
    main()
