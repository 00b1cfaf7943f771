"""Training throughput of the A3C-LSTM family on saac/Seaquest-v0, one process, one table.

Rows (16 envs over 2 worker processes, agent steps per second of training, rollout + update):
  RecurrentA2C A3C-LSTM and SA3C (the paper's trunk, LSTMCell 512, 1024-wide head layer)
  sb3-contrib RecurrentPPO set up as A2C (one epoch, the whole rollout as one batch, no clipping)
      with the same conv trunk as its features extractor, on the same env
  SB3 A2C("CnnPolicy") on its own AtariWrapper pipeline (NatureCNN, about ten times cheaper), for context
and the compute floor: the trunk's FLOPs per agent step (a rollout forward plus the update's
forward and backward) against this CPU's measured conv throughput.
Goals: SA3C / A3C-LSTM >= 0.95; RecurrentA2C / RecurrentPPO-as-A2C >= 1.0.

    python benchmarks/atari_throughput.py --updates 3
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.env_util import make_atari_env, make_vec_env

import saac
from saac.cli import parse_dataclass_args
from saac.policies import PaperConvTrunk


@dataclass
class Args:
    n_envs: int = 16
    """environments per rollout."""
    n_workers: int = 2
    """worker processes stepping the environments."""
    n_steps: int = 20
    """steps per env per update (t_max)."""
    updates: int = 3
    """timed updates per row (after one warm-up update)."""
    seed: int = 0
    """seed of envs and networks."""


def parse_args() -> Args:
    return parse_dataclass_args(Args, __doc__.splitlines()[0])


def saac_env(args: Args):
    return make_vec_env(
        "saac:saac/Seaquest-v0", n_envs=args.n_envs, seed=args.seed,
        vec_env_cls=saac.GroupedSubprocVecEnv, vec_env_kwargs={"n_workers": args.n_workers},
    )  # fmt: skip


def timed(model, args: Args) -> float:
    per_update = args.n_envs * args.n_steps
    model.learn(per_update)  # warm-up
    t = time.perf_counter()
    model.learn(per_update * args.updates, reset_num_timesteps=False)
    return per_update * args.updates / (time.perf_counter() - t)


def recurrent_a2c(variant: str, args: Args) -> float:
    env = saac_env(args)
    try:
        return timed(saac.RecurrentA2C(variant, env, n_steps=args.n_steps, seed=args.seed, clip_reward=1.0), args)
    finally:
        env.close()


def recurrent_ppo_as_a2c(args: Args) -> float:
    from sb3_contrib import RecurrentPPO

    env = saac_env(args)
    try:
        model = RecurrentPPO(
            "CnnLstmPolicy", env, n_steps=args.n_steps, batch_size=args.n_envs * args.n_steps, n_epochs=1,
            clip_range=1e9, normalize_advantage=False, ent_coef=0.01, gamma=0.95, gae_lambda=1.0, seed=args.seed,
            policy_kwargs=dict(features_extractor_class=PaperConvTrunk, lstm_hidden_size=512, net_arch=[],
                               shared_lstm=True, enable_critic_lstm=False, normalize_images=False),
        )  # fmt: skip
        return timed(model, args)
    finally:
        env.close()


def sb3_a2c_atari(args: Args) -> float:
    import ale_py
    from stable_baselines3 import A2C
    from stable_baselines3.common.vec_env import VecFrameStack

    gym.register_envs(ale_py)
    env = VecFrameStack(
        make_atari_env("ALE/Seaquest-v5", n_envs=args.n_envs, seed=args.seed, vec_env_cls=saac.GroupedSubprocVecEnv,
                       vec_env_kwargs={"n_workers": args.n_workers}),
        4,
    )  # fmt: skip
    try:
        return timed(A2C("CnnPolicy", env, n_steps=args.n_steps, seed=args.seed), args)
    finally:
        env.close()


def trunk_flops() -> float:
    """Forward FLOPs of the paper's trunk for one 3x80x80 frame (2 per multiply-add)."""
    total, size = 0, 80
    for conv in PaperConvTrunk(gym.spaces.Box(-1, 1, (3, 80, 80), np.float32)).cnn:
        if isinstance(conv, torch.nn.Conv2d):
            k, s, p = conv.kernel_size[0], conv.stride[0], conv.padding[0]
            size = (size + 2 * p - k) // s + 1
            total += 2 * conv.in_channels * conv.out_channels * k * k * size * size
    return float(total)


def conv_throughput(batch: int) -> float:
    """Measured FLOP/s of the trunk's forward + backward on this CPU."""
    trunk = PaperConvTrunk(gym.spaces.Box(-1, 1, (3, 80, 80), np.float32))
    x = torch.randn(batch, 3, 80, 80)
    trunk(x).sum().backward()
    best = 0.0
    for _ in range(3):
        t = time.perf_counter()
        trunk(x).sum().backward()
        best = max(best, 3 * trunk_flops() * batch / (time.perf_counter() - t))
    return best


def main() -> None:
    args = parse_args()
    torch.manual_seed(args.seed)
    rows = {
        "RecurrentA2C A3C-LSTM": recurrent_a2c("A3C-LSTM", args),
        "RecurrentA2C SA3C": recurrent_a2c("SA3C", args),
        "RecurrentPPO as A2C, same trunk": recurrent_ppo_as_a2c(args),
        "SB3 A2C CnnPolicy, AtariWrapper": sb3_a2c_atari(args),
    }
    flops = trunk_flops()
    rate = conv_throughput(args.n_envs * args.n_steps)
    floor = rate / (4 * flops)  # a rollout forward + the update's forward and backward (2x)
    print(
        f"\nTraining throughput, saac/Seaquest-v0, {args.n_envs} envs on {args.n_workers} workers, t_max {args.n_steps}, torch threads {torch.get_num_threads()}"
    )
    print(
        f"trunk: {flops / 1e6:.1f} MFLOP per frame forward; measured conv throughput {rate / 1e9:.1f} GFLOP/s; floor {floor:.0f} steps/s"
    )
    print(f"{'row':<36} {'steps/s':>9} {'frames/s':>9} {'of floor':>9}")
    skip = {"SB3 A2C CnnPolicy, AtariWrapper": 4}
    for k, v in rows.items():
        print(f"{k:<36} {v:>9.0f} {v * skip.get(k, 3):>9.0f} {v / floor:>9.2f}")
    a, s, r = rows["RecurrentA2C A3C-LSTM"], rows["RecurrentA2C SA3C"], rows["RecurrentPPO as A2C, same trunk"]
    print(f"\n{'ratio':<40} {'measured':>9} {'goal':>8}")
    for name, value, goal in [("SA3C / A3C-LSTM", s / a, 0.95), ("RecurrentA2C SA3C / RecurrentPPO-as-A2C", s / r, 1.0)]:
        print(f"{name:<40} {value:>9.2f} {'>= ' + str(goal):>8} {'ok' if value >= goal else 'MISSED'}")
    print("(frames/s counts emulated frames: saac skips 2..4 frames, 3 on average; AtariWrapper skips 4)")


if __name__ == "__main__":
    main()
