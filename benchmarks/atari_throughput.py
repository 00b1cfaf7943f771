"""Training throughput of the A3C-LSTM family on saac/Seaquest-v0 against its compute floor, one table.

Rows (``n_envs`` envs over ``n_workers`` worker processes, agent steps per second of training,
rollout + update, ``updates`` updates per round):
  env.step alone: the same kind of vec env stepped with uniform random actions, as many steps
  floor: the same network's ``n_steps`` rollout forward passes on ``n_envs`` synthetic
      observations plus its update, the env removed (benchmarks/floor.py), same batch and threads
  RecurrentA2C A3C-LSTM and SA3C (the paper's trunk, LSTMCell 512, 1024-wide head layer), with
      the synchronous rollout and with ``async_rollout=True`` (half the envs step while the
      network acts for the other half; the same model and envs, so the rows differ in that alone)
  sb3-contrib RecurrentPPO set up as A2C (one epoch, the whole rollout as one batch, no clipping)
      with the same conv trunk as its features extractor, on the same env
  SB3 A2C("CnnPolicy") on its own AtariWrapper pipeline (NatureCNN, about ten times cheaper), for context
Rows are timed in interleaved rounds (a loaded machine slows them alike); each keeps its best
round and prints its spread over rounds, (slowest - fastest) / fastest. The env share is env
time / training time over the same steps (best rounds): what the async rollout can hide at most.
Goals: end-to-end >= 0.9 of the floor (the env hidden behind the network), SA3C / A3C-LSTM >= 0.95,
RecurrentA2C / RecurrentPPO-as-A2C >= 1.0.

    python benchmarks/atari_throughput.py --updates 1 --rounds 3
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_atari_env, make_vec_env
from stable_baselines3.common.vec_env import VecEnv

import saac
from floor import Floor
from saac.cli import parse_dataclass_args
from saac.policies import PaperConvTrunk


@dataclass
class Args:
    n_envs: int = 16
    """environments per rollout."""
    n_workers: int = 2
    """worker processes stepping the environments (the async rows need 2 or more)."""
    n_steps: int = 20
    """steps per env per update (t_max)."""
    updates: int = 1
    """timed updates per round and row (after one warm-up update)."""
    rounds: int = 3
    """interleaved timing rounds; each row keeps its best."""
    threads: int = 0
    """torch threads (0: torch's default)."""
    context: bool = True
    """also time SB3's A2C CnnPolicy on its AtariWrapper pipeline."""
    seed: int = 0
    """seed of envs and networks."""


def parse_args() -> Args:
    return parse_dataclass_args(Args, __doc__.splitlines()[0])


def saac_env(args: Args) -> VecEnv:
    return make_vec_env(
        "saac:saac/Seaquest-v0", n_envs=args.n_envs, seed=args.seed,
        vec_env_cls=saac.GroupedSubprocVecEnv, vec_env_kwargs={"n_workers": args.n_workers},
    )  # fmt: skip


def training(model: BaseAlgorithm, args: Args, **settings: object) -> Callable[[], float]:
    """Seconds for ``args.updates`` updates of ``model`` with ``settings`` set on it first."""

    def run() -> float:
        for k, v in settings.items():
            setattr(model, k, v)
        t = time.perf_counter()
        model.learn(args.n_envs * args.n_steps * args.updates, reset_num_timesteps=False)
        return time.perf_counter() - t

    return run


def stepping(env: VecEnv, args: Args) -> Callable[[], float]:
    """Seconds for the env steps of ``args.updates`` rollouts, uniform random actions."""
    rng, n = np.random.default_rng(args.seed), int(env.action_space.n)  # type: ignore[attr-defined]

    def run() -> float:
        actions = rng.integers(n, size=(args.n_steps * args.updates, env.num_envs))
        t = time.perf_counter()
        for a in actions:
            env.step(a)
        return time.perf_counter() - t

    return run


def floor(variant: str, env: VecEnv, args: Args) -> Callable[[], float]:
    f = Floor(saac.RecurrentA2C(variant, env, n_steps=args.n_steps, seed=args.seed))  # a model of its own; env never stepped
    return lambda: sum(f() for _ in range(args.updates))


def recurrent_ppo_as_a2c(env: VecEnv, args: Args) -> BaseAlgorithm:
    from sb3_contrib import RecurrentPPO

    return RecurrentPPO(
        "CnnLstmPolicy", env, n_steps=args.n_steps, batch_size=args.n_envs * args.n_steps, n_epochs=1,
        clip_range=1e9, normalize_advantage=False, ent_coef=0.01, gamma=0.95, gae_lambda=1.0, seed=args.seed,
        policy_kwargs=dict(features_extractor_class=PaperConvTrunk, lstm_hidden_size=512, net_arch=[],
                           shared_lstm=True, enable_critic_lstm=False, normalize_images=False),
    )  # fmt: skip


def sb3_a2c_atari(args: Args) -> BaseAlgorithm:
    import ale_py
    from stable_baselines3 import A2C
    from stable_baselines3.common.vec_env import VecFrameStack

    gym.register_envs(ale_py)
    env = VecFrameStack(
        make_atari_env("ALE/Seaquest-v5", n_envs=args.n_envs, seed=args.seed, vec_env_cls=saac.GroupedSubprocVecEnv,
                       vec_env_kwargs={"n_workers": args.n_workers}),
        4,
    )  # fmt: skip
    return A2C("CnnPolicy", env, n_steps=args.n_steps, seed=args.seed)


def main() -> None:
    args = parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    per_round = args.n_envs * args.n_steps * args.updates
    can_async = args.n_workers >= 2
    models: dict[str, BaseAlgorithm] = {}
    env = saac_env(args)
    env.reset()
    rows: dict[str, Callable[[], float]] = {"env.step alone": stepping(env, args)}
    for variant in ("A3C-LSTM", "SA3C"):
        m = models[variant] = saac.RecurrentA2C(variant, saac_env(args), n_steps=args.n_steps, seed=args.seed, clip_reward=1.0)
        rows[f"floor {variant} (network only)"] = floor(variant, m.get_env(), args)  # type: ignore[arg-type]  # set above
        rows[f"RecurrentA2C {variant}"] = training(m, args, async_rollout=False)
        if can_async:
            rows[f"RecurrentA2C {variant} async"] = training(m, args, async_rollout=True)
    models["ppo"] = recurrent_ppo_as_a2c(saac_env(args), args)
    rows["RecurrentPPO as A2C, same trunk"] = training(models["ppo"], args)
    if args.context:
        models["a2c"] = sb3_a2c_atari(args)
        rows["SB3 A2C CnnPolicy, AtariWrapper"] = training(models["a2c"], args)
    for model in models.values():  # warm-up: the first update builds the optimiser state
        model.learn(args.n_envs * args.n_steps)
    times: dict[str, list[float]] = {k: [] for k in rows}
    for _ in range(args.rounds):
        for k, run in rows.items():
            times[k].append(run())
    env.close()
    for model in models.values():
        model.get_env().close()  # type: ignore[union-attr]  # every model here has its env
    rate = {k: per_round / min(v) for k, v in times.items()}

    print(f"\nTraining throughput, saac/Seaquest-v0, {args.n_envs} envs on {args.n_workers} workers, t_max {args.n_steps}, "
          f"{args.rounds} rounds x {args.updates} updates, torch threads {torch.get_num_threads()} (best round; spread over rounds)")  # fmt: skip
    print(f"{'row':<36} {'steps/s':>9} {'frames/s':>9} {'spread':>8} {'env share':>10} {'of floor':>9}")
    skip = {"SB3 A2C CnnPolicy, AtariWrapper": 4}
    for k, v in rate.items():
        ref = rate["floor SA3C (network only)" if "SA3C" in k else "floor A3C-LSTM (network only)"]
        spread = (max(times[k]) - min(times[k])) / min(times[k])
        share = min(times["env.step alone"]) / min(times[k])
        print(f"{k:<36} {v:>9.1f} {v * skip.get(k, 3):>9.0f} {spread:>7.0%} {share:>9.0%} {v / ref:>9.2f}")
    a, s = rate["floor A3C-LSTM (network only)"], rate["floor SA3C (network only)"]
    tag = " async" if can_async else ""
    goals = [
        (f"A3C-LSTM{tag} / its floor", rate[f"RecurrentA2C A3C-LSTM{tag}"] / a, 0.9),
        (f"SA3C{tag} / its floor", rate[f"RecurrentA2C SA3C{tag}"] / s, 0.9),
        (f"SA3C / A3C-LSTM{tag}", rate[f"RecurrentA2C SA3C{tag}"] / rate[f"RecurrentA2C A3C-LSTM{tag}"], 0.95),
        ("SA3C / A3C-LSTM, synchronous", rate["RecurrentA2C SA3C"] / rate["RecurrentA2C A3C-LSTM"], 0.95),
        (f"RecurrentA2C SA3C{tag} / RecurrentPPO-as-A2C", rate[f"RecurrentA2C SA3C{tag}"] / rate["RecurrentPPO as A2C, same trunk"], 1.0),
        ("RecurrentA2C SA3C sync / RecurrentPPO-as-A2C", rate["RecurrentA2C SA3C"] / rate["RecurrentPPO as A2C, same trunk"], 1.0),
    ]  # fmt: skip
    if can_async:
        goals.insert(2, ("A3C-LSTM async / sync", rate["RecurrentA2C A3C-LSTM async"] / rate["RecurrentA2C A3C-LSTM"], 1.0))
    print(f"\n{'ratio':<46} {'measured':>9} {'goal':>8}")
    for name, value, goal in goals:
        print(f"{name:<46} {value:>9.2f} {'>= ' + str(goal):>8} {'ok' if value >= goal else 'MISSED'}")
    if not can_async:
        print("(no async rows: async_rollout needs --n-workers 2 or more)")
    print("(the async rollout can hide the env only where a core is free while the network runs: fewer torch threads")
    print(" than cores, or a GPU; frames/s counts emulated frames: saac skips 2..4 frames, 3 on average; AtariWrapper 4)")


if __name__ == "__main__":
    main()
