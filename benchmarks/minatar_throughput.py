"""Training throughput of the A3C-LSTM family on a MinAtar game against its compute floor, one
table, and what it makes of the ``minatar`` preset's budget.

Rows (``n_envs`` envs, agent steps per second; a MinAtar step is one frame; the preset's network:
MinAtar's trunk, LSTMCell and heads of width 128, t_max 5):
  env.step alone: the envs in one process (DummyVecEnv) stepped with uniform random actions
  floor: the same network's ``n_steps`` rollout forward passes on ``n_envs`` synthetic
      observations plus its update, the env removed (benchmarks/floor.py), same batch and threads
  RecurrentA2C A3C-LSTM and SA3C: rollout + update with the envs in this process (DummyVecEnv),
      over ``n_workers`` worker processes (GroupedSubprocVecEnv), and there with
      ``async_rollout=True`` (the same model and envs as the row before, so they differ in that alone)
  sb3-contrib RecurrentPPO set up as A2C (one epoch, the whole rollout as one batch, no clipping)
      with the same trunk, LSTM width and envs in this process
Here the env and the rollout's Python, not the convolutions, are the cost. The env share is env
time / training time over the same steps (best rounds). Rows are timed in interleaved rounds;
each keeps its best round and prints its spread over rounds, (slowest - fastest) / fastest.
Goals: the best end-to-end row >= 0.9 of the floor, SA3C / A3C-LSTM >= 0.95, RecurrentA2C /
RecurrentPPO-as-A2C >= 1.0.

    python benchmarks/minatar_throughput.py --game Breakout --rounds 5 --updates 50
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv

import saac
from floor import Floor
from saac import validation
from saac.bench.config import PRESETS
from saac.cli import parse_dataclass_args
from saac.envs.minatar import GAMES
from saac.policies.minatar import MinAtarTrunk

PRESET = PRESETS["minatar"]


@dataclass
class Args:
    game: str = "Breakout"
    """MinAtar game (saac/MinAtar-<game>-v0)."""
    n_envs: int = PRESET["n_envs"]
    """environments per rollout (the minatar preset's)."""
    n_steps: int = PRESET["n_steps"]
    """steps per env per update (t_max, the minatar preset's)."""
    n_workers: int = 2
    """worker processes of the GroupedSubprocVecEnv rows (the async rows need 2 or more)."""
    updates: int = 50
    """updates per timed round and row."""
    rounds: int = 5
    """interleaved timing rounds; each row keeps its best."""
    threads: int = 1
    """torch threads (1 gives stable timings on shared machines)."""
    seed: int = 0
    """seed of envs and networks."""


def parse_args() -> Args:
    args = parse_dataclass_args(Args, __doc__.splitlines()[0])
    validation.choice("game", args.game, tuple(GAMES))
    return args


def vec_env(args: Args, grouped: bool = False) -> VecEnv:
    kwargs = dict(vec_env_cls=saac.GroupedSubprocVecEnv, vec_env_kwargs={"n_workers": args.n_workers}) if grouped else {}
    return make_vec_env(f"saac/MinAtar-{args.game}-v0", n_envs=args.n_envs, seed=args.seed, **kwargs)  # type: ignore[arg-type]


def model(variant: str, env: VecEnv, args: Args) -> saac.RecurrentA2C:
    kwargs = dict(features_extractor_class=MinAtarTrunk, lstm_hidden_size=PRESET["lstm_hidden_size"], head_dim=PRESET["head_dim"])
    return saac.RecurrentA2C(
        variant, env, learning_rate=PRESET["learning_rate"], n_steps=args.n_steps, gamma=PRESET["gamma"],
        seed=args.seed, policy_kwargs=kwargs,
    )  # fmt: skip


def recurrent_ppo_as_a2c(env: VecEnv, args: Args) -> BaseAlgorithm:
    from sb3_contrib import RecurrentPPO

    return RecurrentPPO(
        "MlpLstmPolicy", env, n_steps=args.n_steps, batch_size=args.n_envs * args.n_steps, n_epochs=1,
        clip_range=1e9, normalize_advantage=False, ent_coef=0.01, gamma=PRESET["gamma"], gae_lambda=1.0,
        learning_rate=PRESET["learning_rate"], seed=args.seed,
        policy_kwargs=dict(features_extractor_class=MinAtarTrunk, lstm_hidden_size=PRESET["lstm_hidden_size"],
                           net_arch=[], shared_lstm=True, enable_critic_lstm=False),
    )  # fmt: skip


def training(m: BaseAlgorithm, steps: int, **settings: object) -> Callable[[], float]:
    """Seconds for ``steps`` training steps of ``m`` with ``settings`` set on it first."""

    def run() -> float:
        for k, v in settings.items():
            setattr(m, k, v)
        t = time.perf_counter()
        m.learn(steps, reset_num_timesteps=False)
        return time.perf_counter() - t

    return run


def stepping(env: VecEnv, rng: np.random.Generator, steps: int) -> Callable[[], float]:
    """Seconds for ``steps`` vec-env steps of uniform random actions."""
    n = int(env.action_space.n)  # type: ignore[attr-defined]

    def run() -> float:
        actions = rng.integers(n, size=(steps, env.num_envs))
        t = time.perf_counter()
        for a in actions:
            env.step(a)
        return time.perf_counter() - t

    return run


def main() -> None:
    args = parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    per_round = args.n_envs * args.n_steps * args.updates
    can_async = args.n_workers >= 2
    env = vec_env(args)
    env.reset()
    rows: dict[str, Callable[[], float]] = {
        "env.step alone": stepping(env, np.random.default_rng(args.seed), per_round // args.n_envs)
    }
    models: list[BaseAlgorithm] = []
    for variant in ("A3C-LSTM", "SA3C"):
        floor = Floor(model(variant, env, args))  # a model of its own; env never stepped
        rows[f"floor {variant} (network only)"] = lambda f=floor: sum(f() for _ in range(args.updates))
        models += [model(variant, vec_env(args), args), model(variant, vec_env(args, grouped=True), args)]
        rows[f"{variant}, envs in-process"] = training(models[-2], per_round)
        rows[f"{variant}, {args.n_workers} workers"] = training(models[-1], per_round, async_rollout=False)
        if can_async:
            rows[f"{variant}, {args.n_workers} workers async"] = training(models[-1], per_round, async_rollout=True)
    models.append(recurrent_ppo_as_a2c(vec_env(args), args))
    rows["RecurrentPPO as A2C, in-process"] = training(models[-1], per_round)
    for m in models:  # warm-up: the first update builds the optimiser state
        m.learn(args.n_envs * args.n_steps)
    times: dict[str, list[float]] = {k: [] for k in rows}
    for _ in range(args.rounds):
        for k, run in rows.items():
            times[k].append(run())
    env.close()
    for m in models:
        m.get_env().close()  # type: ignore[union-attr]  # every model here has its env
    best = {k: min(v) for k, v in times.items()}
    rate = {k: per_round / v for k, v in best.items()}

    print(f"\nTraining throughput, saac/MinAtar-{args.game}-v0, {args.n_envs} envs, t_max {args.n_steps}, "
          f"{args.rounds} rounds x {per_round} steps, torch threads {torch.get_num_threads()} (best round; spread over rounds)")  # fmt: skip
    print(f"{'row':<36} {'steps/s':>9} {'spread':>8} {'env share':>10} {'of floor':>9}")
    for k, v in times.items():
        floor_key = "floor SA3C (network only)" if "SA3C" in k else "floor A3C-LSTM (network only)"
        share = best["env.step alone"] / best[k]
        spread = (max(v) - min(v)) / min(v)
        print(f"{k:<36} {rate[k]:>9.0f} {spread:>7.0%} {share:>9.0%} {rate[k] / rate[floor_key]:>9.2f}")

    def fastest(variant: str) -> tuple[str, float]:
        k = max((k for k in rate if k.startswith(f"{variant},")), key=rate.__getitem__)
        return k, rate[k]

    (ka, a), (ks, s) = fastest("A3C-LSTM"), fastest("SA3C")
    ppo = rate["RecurrentPPO as A2C, in-process"]
    print(f"\n{'ratio':<58} {'measured':>9} {'goal':>8}")
    for name, value, goal in [
        (f"{ka} / its floor", a / rate["floor A3C-LSTM (network only)"], 0.9),
        (f"{ks} / its floor", s / rate["floor SA3C (network only)"], 0.9),
        ("SA3C / A3C-LSTM, fastest rows", s / a, 0.95),
        ("SA3C / A3C-LSTM, envs in-process", rate["SA3C, envs in-process"] / rate["A3C-LSTM, envs in-process"], 0.95),
        ("RecurrentA2C SA3C fastest / RecurrentPPO-as-A2C", s / ppo, 1.0),
        ("RecurrentA2C SA3C in-process / RecurrentPPO-as-A2C", rate["SA3C, envs in-process"] / ppo, 1.0),
    ]:
        print(f"{name:<58} {value:>9.2f} {'>= ' + str(goal):>8} {'ok' if value >= goal else 'MISSED'}")
    frames = PRESET["frames"]
    n_runs = len(PRESET["models"]) * len(PRESET["envs"]) * PRESET["runs"]
    hours = frames / a / 3600
    print(f"\nminatar preset: {frames:,} frames per run -> {hours:.2f} h per run of training at the fastest A3C-LSTM rate; "
          f"{n_runs} runs -> {hours * n_runs:.1f} core-hours (validation and tests not counted)")  # fmt: skip


if __name__ == "__main__":
    main()
