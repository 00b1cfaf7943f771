"""Training throughput of the A3C-LSTM family on a MinAtar game, one process, one table, and what
it makes of the ``minatar`` preset's budget.

Rows (``n_envs`` envs in one process, DummyVecEnv, agent steps per second; a MinAtar step is one frame):
  env.step alone: the same vec env stepped with uniform random actions, as many steps as a training round
  RecurrentA2C A3C-LSTM and SA3C: rollout + update with the MinAtar trunk, LSTMCell and heads of the preset
The env share is env time / training time over the same steps (best rounds); the rest is the network
and the rollout's bookkeeping. Rows are timed in interleaved rounds; each keeps its best round, the
spread over rounds is printed.

    python benchmarks/minatar_throughput.py --game Breakout --rounds 5 --updates 50
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import numpy as np
import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv

import saac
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


def vec_env(args: Args) -> VecEnv:
    return make_vec_env(f"saac/MinAtar-{args.game}-v0", n_envs=args.n_envs, seed=args.seed)


def model(variant: str, args: Args) -> saac.RecurrentA2C:
    kwargs = dict(features_extractor_class=MinAtarTrunk, lstm_hidden_size=PRESET["lstm_hidden_size"], head_dim=PRESET["head_dim"])
    return saac.RecurrentA2C(
        variant, vec_env(args), learning_rate=PRESET["learning_rate"], n_steps=args.n_steps, gamma=PRESET["gamma"],
        seed=args.seed, policy_kwargs=kwargs,
    )  # fmt: skip


def step_env(env: VecEnv, rng: np.random.Generator, steps: int) -> float:
    """Seconds for ``steps`` vec-env steps of uniform random actions."""
    n = int(env.action_space.n)  # type: ignore[attr-defined]
    actions = rng.integers(n, size=(steps, env.num_envs))
    t = time.perf_counter()
    for a in actions:
        env.step(a)
    return time.perf_counter() - t


def main() -> None:
    args = parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    per_round = args.n_envs * args.n_steps * args.updates
    env, rng = vec_env(args), np.random.default_rng(args.seed)
    env.reset()
    models = {"RecurrentA2C A3C-LSTM": model("A3C-LSTM", args), "RecurrentA2C SA3C": model("SA3C", args)}
    for m in models.values():  # warm-up: the first update builds the optimiser state
        m.learn(args.n_envs * args.n_steps)
    step_env(env, rng, args.n_steps)
    times: dict[str, list[float]] = {"env.step alone": [], **{k: [] for k in models}}
    for _ in range(args.rounds):
        times["env.step alone"].append(step_env(env, rng, per_round // args.n_envs))
        for name, m in models.items():
            t = time.perf_counter()
            m.learn(per_round, reset_num_timesteps=False)
            times[name].append(time.perf_counter() - t)
    env.close()
    best = {k: min(v) for k, v in times.items()}

    print(f"\nTraining throughput, saac/MinAtar-{args.game}-v0, {args.n_envs} envs (one process), t_max {args.n_steps}, "
          f"{args.rounds} rounds x {per_round} steps, torch threads {torch.get_num_threads()}")  # fmt: skip
    print(f"{'row':<24} {'frames/s':>9} {'median':>9} {'spread':>8} {'env share':>10}")
    for k, v in times.items():
        share = best["env.step alone"] / best[k]
        spread = (max(v) - min(v)) / min(v)
        print(f"{k:<24} {per_round / best[k]:>9.0f} {per_round / statistics.median(v):>9.0f} {spread:>7.1%} {share:>9.1%}")
    frames = PRESET["frames"]
    n_runs = len(PRESET["models"]) * len(PRESET["envs"]) * PRESET["runs"]
    hours = frames / (per_round / best["RecurrentA2C A3C-LSTM"]) / 3600
    print(f"\nminatar preset: {frames:,} frames per run -> {hours:.2f} h per run of training at the A3C-LSTM rate; "
          f"{n_runs} runs -> {hours * n_runs:.1f} core-hours (validation and tests not counted)")  # fmt: skip


if __name__ == "__main__":
    main()
