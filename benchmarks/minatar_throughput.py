"""MinAtar throughput: the native env against the ``minatar`` package, and A3C-LSTM training on the
native vector with wide batches against today's path (the package's env, 16 envs), two tables.

Table 1 (every game; agent steps per second, a MinAtar step is one frame; uniform random actions):
  native: ``saac.MinAtarVecEnv`` with ``wide_envs`` envs, one native call per vector step
  package: the ``minatar`` package's env through Gymnasium in SB3's ``DummyVecEnv``
      (``gym.make(id, backend="minatar")``, Monitor and TimeLimit as ``make_vec_env`` wraps them)
Table 2 (``game``; training frames per second; the ``minatar`` preset's network: MinAtar's trunk,
LSTMCell and heads of width 128, t_max ``n_steps``):
  RecurrentA2C A3C-LSTM on the package's env with ``narrow_envs`` envs (today's path), on the
      native env with ``narrow_envs`` and with ``wide_envs`` envs; SA3C on the native env, wide
  sb3-contrib RecurrentPPO set up as A2C (one epoch, the whole rollout as one batch, no clipping)
      with the same trunk, LSTM width and native envs, wide
  floor: A3C-LSTM's network alone at the wide batch (benchmarks/floor.py: its rollout forwards on
      synthetic observations and its update, the env removed)
  env alone: the native env stepped at the wide batch; its share of a training step is env time /
      training time over the same frames.
  SA3C on the native env, narrow (the studies' batch), as saac builds it and with SB3's checked
      Categorical swapped in (torch's ``validate_args`` on): what the unchecked distribution saves;
      and with torch's single-tensor Adam (``foreach=False``, torch's CPU default) instead of
      saac's default multi-tensor one: what the foreach update saves (the same weights bit for bit).
Rows are timed in interleaved rounds over the same frames; each keeps its best round and prints
its spread over rounds, (slowest - fastest) / fastest.
Goals: native >= 1M steps/s for every game and >= 10x the package through DummyVecEnv; A3C-LSTM
on the native env, wide, >= 3x today's path; the env's share <= 5%; SA3C / A3C-LSTM >= 0.95;
RecurrentA2C / RecurrentPPO-as-A2C >= 1.0; SA3C unchecked / checked >= 1.05; SA3C foreach / single-tensor
Adam >= 1.0 (not slower; the same weights).

    python benchmarks/minatar_throughput.py --game Breakout --rounds 5
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.distributions import CategoricalDistribution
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
    """MinAtar game of the training table (saac/MinAtar-<game>-v0)."""
    games: str = ",".join(GAMES)
    """games of the env table, comma-separated."""
    wide_envs: int = 64
    """the wide batch: envs of the native rows."""
    narrow_envs: int = 16
    """envs of today's path (the package's env) and of the native narrow row."""
    n_steps: int = PRESET["n_steps"]
    """steps per env per update (t_max, the minatar preset's)."""
    env_steps: int = 2000
    """vector steps per timed round of the env table (the package row takes a tenth of them)."""
    updates: int = 20
    """updates of the wide batch per timed training round; every training row trains the same frames."""
    rounds: int = 5
    """interleaved timing rounds; each row keeps its best."""
    threads: int = 1
    """torch threads (1 gives stable timings on shared machines)."""
    seed: int = 0
    """seed of envs and networks."""


def parse_args() -> Args:
    args = parse_dataclass_args(Args, __doc__.splitlines()[0])
    validation.choice("game", args.game, tuple(GAMES))
    for g in args.games.split(","):
        validation.choice("games", g, tuple(GAMES))
    if args.wide_envs < 1 or args.narrow_envs < 1 or args.wide_envs * args.updates % args.narrow_envs:
        raise ValueError("wide_envs and narrow_envs must be >= 1, narrow_envs dividing wide_envs * updates")
    return args


def package_env(game: str, n_envs: int, seed: int) -> VecEnv:
    return make_vec_env(f"saac/MinAtar-{game}-v0", n_envs=n_envs, seed=seed, env_kwargs={"backend": "minatar"})


def native_env(game: str, n_envs: int, seed: int) -> VecEnv:
    return saac.MinAtarVecEnv(game, n_envs, seed=seed)


def model(variant: str, env: VecEnv, args: Args) -> saac.RecurrentA2C:
    kwargs = dict(features_extractor_class=MinAtarTrunk, lstm_hidden_size=PRESET["lstm_hidden_size"], head_dim=PRESET["head_dim"])
    return saac.RecurrentA2C(
        variant, env, learning_rate=PRESET["learning_rate"], n_steps=args.n_steps, gamma=PRESET["gamma"],
        seed=args.seed, policy_kwargs=kwargs,
    )  # fmt: skip


def recurrent_ppo_as_a2c(env: VecEnv, args: Args) -> BaseAlgorithm:
    from sb3_contrib import RecurrentPPO

    return RecurrentPPO(
        "MlpLstmPolicy", env, n_steps=args.n_steps, batch_size=env.num_envs * args.n_steps, n_epochs=1,
        clip_range=1e9, normalize_advantage=False, ent_coef=0.01, gamma=PRESET["gamma"], gae_lambda=1.0,
        learning_rate=PRESET["learning_rate"], seed=args.seed,
        policy_kwargs=dict(features_extractor_class=MinAtarTrunk, lstm_hidden_size=PRESET["lstm_hidden_size"],
                           net_arch=[], shared_lstm=True, enable_critic_lstm=False),
    )  # fmt: skip


def training(m: BaseAlgorithm, steps: int) -> Callable[[], float]:
    """Seconds for ``steps`` training steps of ``m``."""

    def run() -> float:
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


def timed(rows: dict[str, Callable[[], float]], rounds: int) -> dict[str, list[float]]:
    times: dict[str, list[float]] = {k: [] for k in rows}
    for _ in range(rounds):
        for k, run in rows.items():
            times[k].append(run())
    return times


def spread(v: list[float]) -> float:
    return (max(v) - min(v)) / min(v)


def verdict(value: float, goal: float) -> str:
    return "ok" if value >= goal else "MISSED"


def env_table(args: Args) -> list[tuple[str, float, float]]:
    """(game, native steps/s, native / package) per game, after printing the table."""
    print(f"\nMinAtar env alone, {args.wide_envs} envs, uniform random actions, {args.rounds} rounds "
          f"(best round; spread over rounds)")  # fmt: skip
    print(f"{'game':<14} {'native steps/s':>15} {'spread':>7} {'package steps/s':>16} {'spread':>7} {'ratio':>7}")
    out = []
    for game in args.games.split(","):
        native, package = native_env(game, args.wide_envs, args.seed), package_env(game, args.wide_envs, args.seed)
        native.reset()
        package.reset()
        rows = {
            "native": stepping(native, np.random.default_rng(args.seed), args.env_steps),
            "package": stepping(package, np.random.default_rng(args.seed), max(1, args.env_steps // 10)),
        }
        times = timed(rows, args.rounds)
        rate_n = args.env_steps * args.wide_envs / min(times["native"])
        rate_p = max(1, args.env_steps // 10) * args.wide_envs / min(times["package"])
        print(f"{game:<14} {rate_n:>15,.0f} {spread(times['native']):>6.0%} {rate_p:>16,.0f} "
              f"{spread(times['package']):>6.0%} {rate_n / rate_p:>7.1f}")  # fmt: skip
        out.append((game, rate_n, rate_n / rate_p))
        native.close()
        package.close()
    return out


def training_table(args: Args) -> dict[str, float]:
    frames = args.wide_envs * args.n_steps * args.updates
    wide, narrow = args.wide_envs, args.narrow_envs
    g = args.game
    floor = Floor(model("A3C-LSTM", native_env(g, wide, args.seed), args))
    alone = native_env(g, wide, args.seed)
    alone.reset()
    models = {
        f"A3C-LSTM, package env, {narrow} envs (today)": model("A3C-LSTM", package_env(g, narrow, args.seed), args),
        f"A3C-LSTM, native, {narrow} envs": model("A3C-LSTM", native_env(g, narrow, args.seed), args),
        f"A3C-LSTM, native, {wide} envs": model("A3C-LSTM", native_env(g, wide, args.seed), args),
        f"SA3C, native, {wide} envs": model("SA3C", native_env(g, wide, args.seed), args),
        f"RecurrentPPO as A2C, native, {wide} envs": recurrent_ppo_as_a2c(native_env(g, wide, args.seed), args),
        f"SA3C, native, {narrow} envs": model("SA3C", native_env(g, narrow, args.seed), args),
        f"SA3C, native, {narrow} envs, checked": model("SA3C", native_env(g, narrow, args.seed), args),
        f"SA3C, native, {narrow} envs, single-tensor Adam": model("SA3C", native_env(g, narrow, args.seed), args),
    }
    for group in models[f"SA3C, native, {narrow} envs, single-tensor Adam"].policy.optimizer.param_groups:
        group["foreach"] = False  # torch's CPU default: one Python step per parameter
    # the row before with torch's argument checks on (SB3's Categorical): what saac's unchecked one saves
    checked = models[f"SA3C, native, {narrow} envs, checked"].policy
    checked.action_dist = CategoricalDistribution(checked.action_dist.action_dim)
    for m in models.values():  # warm-up: the first update builds the optimiser state
        m.learn(m.n_envs * args.n_steps)
    rows: dict[str, Callable[[], float]] = {k: training(m, frames) for k, m in models.items()}
    rows[f"floor A3C-LSTM, {wide} envs (network only)"] = lambda: sum(floor() for _ in range(args.updates))
    rows[f"env alone, native, {wide} envs"] = stepping(alone, np.random.default_rng(args.seed), frames // wide)
    times = timed(rows, args.rounds)
    for m in models.values():
        m.get_env().close()  # type: ignore[union-attr]  # every model here has its env
    rate = {k: frames / min(v) for k, v in times.items()}
    env_key = f"env alone, native, {wide} envs"
    print(f"\nTraining throughput, saac/MinAtar-{g}-v0, t_max {args.n_steps}, {args.rounds} rounds x {frames} frames, "
          f"torch threads {torch.get_num_threads()} (best round; spread over rounds)")  # fmt: skip
    print(f"{'row':<46} {'frames/s':>9} {'spread':>7} {'env share':>10}")
    for k, v in times.items():
        share = f"{min(times[env_key]) / min(v):>9.1%}" if "native" in k and k != env_key else f"{'':>9}"
        print(f"{k:<46} {rate[k]:>9.0f} {spread(v):>6.0%} {share:>10}")
    return {k.split(" (")[0]: r for k, r in rate.items()} | {
        "env share": min(times[env_key]) / min(times[f"A3C-LSTM, native, {wide} envs"])
    }


def main() -> None:
    args = parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    games = env_table(args)
    r = training_table(args)
    wide, narrow = args.wide_envs, args.narrow_envs
    a_wide, today = r[f"A3C-LSTM, native, {wide} envs"], r[f"A3C-LSTM, package env, {narrow} envs"]
    print(f"\n{'ratio':<62} {'measured':>10} {'goal':>10}")
    goals = [(f"native env steps/s, {g}", v, 1e6) for g, v, _ in games]
    goals += [(f"native / package through DummyVecEnv, {g}", x, 10.0) for g, _, x in games]
    goals += [
        (f"A3C-LSTM native {wide} envs / today's path ({narrow} envs, package env)", a_wide / today, 3.0),
        (f"SA3C / A3C-LSTM, native {wide} envs", r[f"SA3C, native, {wide} envs"] / a_wide, 0.95),
        (
            f"RecurrentA2C A3C-LSTM / RecurrentPPO-as-A2C, native {wide} envs",
            a_wide / r[f"RecurrentPPO as A2C, native, {wide} envs"],
            1.0,
        ),
        (
            f"SA3C unchecked / checked Categorical, native {narrow} envs",
            r[f"SA3C, native, {narrow} envs"] / r[f"SA3C, native, {narrow} envs, checked"],
            1.05,
        ),
        (
            f"SA3C foreach / single-tensor Adam, native {narrow} envs",
            r[f"SA3C, native, {narrow} envs"] / r[f"SA3C, native, {narrow} envs, single-tensor Adam"],
            1.0,
        ),
    ]
    for name, value, goal in goals:
        shown = f"{value:>10,.0f}" if goal >= 1e6 else f"{value:>10.2f}"
        print(f"{name:<62} {shown} {'>= ' + (f'{goal:,.0f}' if goal >= 1e6 else str(goal)):>10} {verdict(value, goal)}")
    share = r["env share"]
    print(f"{'env share of an A3C-LSTM step, native ' + str(wide) + ' envs':<62} {share:>10.1%} {'<= 5%':>10} "
          f"{'ok' if share <= 0.05 else 'MISSED'}")  # fmt: skip
    frames = PRESET["frames"]
    n_runs = len(PRESET["models"]) * len(PRESET["envs"]) * PRESET["runs"]
    hours = frames / a_wide / 3600
    print(f"\nminatar preset: {frames:,} frames per run -> {hours:.2f} h per run of training at the native {wide}-env "
          f"A3C-LSTM rate; {n_runs} runs -> {hours * n_runs:.1f} core-hours (validation and tests not counted)")  # fmt: skip


if __name__ == "__main__":
    main()
