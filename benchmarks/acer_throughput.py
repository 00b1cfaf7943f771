"""ACER-family training throughput on CarRacing frames (paper section 4.2), one process, one table.

Rows: ACER, SACER (the SA layer, activations sampled in rollouts and replays) and NN-ACER (NoisyNet
policy and Q heads) on ``saac/CarRacing-v0`` (3x80x80 float frames, the paper's conv trunk, 9
discrete actions), ``n_envs`` envs in one process (DummyVecEnv; one CarRacing step is one frame):
  update: one on-policy update on the latest segment + ``replays`` replayed updates on stored
    segments (the mean of ACER's Poisson(4) draws), each with the average network's forward
    pass and the trust region;
  iteration: ``learn`` over whole iterations (rollout of ``n_steps`` x ``n_envs`` + the on-policy
    update + Poisson(``replays``) replayed ones; the models draw the same counts), in frames/s;
  env.step alone: the same vec env stepped with uniform random actions, as many frames.
The env share is env time / iteration time over the same frames (best rounds). Rows are timed in
interleaved rounds; each keeps its best round, the spread over rounds is printed. Wall time and
the process's CPU time are both kept (one torch thread: CPU time is the work done, which a busy
machine disturbs less). Goals: SACER / ACER <= 1.05 and NN-ACER / ACER <= 1.05 (update time,
judged on CPU time; the wall-clock ratio is printed beside it).

    python benchmarks/acer_throughput.py --rounds 5 --iterations 4 --n-envs 4
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv

import saac
from saac import validation
from saac.cli import parse_dataclass_args

VARIANTS = ("ACER", "SACER", "NN-ACER")


@dataclass
class Args:
    n_envs: int = 1
    """CarRacing envs per rollout (one process)."""
    n_steps: int = 20
    """steps per env per segment (ACER's default)."""
    replays: int = 4
    """replayed updates per timed update row, and the Poisson mean of the iteration rows (ACER's 4)."""
    iterations: int = 1
    """iterations per timed round and row."""
    rounds: int = 3
    """interleaved timing rounds; each row keeps its best."""
    latent_dim: int = 512
    """width of the shared activation cat[x, z] read by the heads."""
    lstm: bool = False
    """put an LSTMCell (512) between the conv trunk and the shared layer."""
    threads: int = 1
    """torch threads (1 gives stable timings on shared machines)."""
    seed: int = 0
    """seed of envs and networks."""


def parse_args() -> Args:
    args = parse_dataclass_args(Args, __doc__.splitlines()[0])
    for name in ("n_envs", "n_steps", "iterations", "rounds"):
        validation.integer(name, getattr(args, name), low=1)
    validation.integer("replays", args.replays, low=0)
    return args


def vec_env(args: Args) -> VecEnv:
    return make_vec_env("saac/CarRacing-v0", n_envs=args.n_envs, seed=args.seed)


def model(variant: str, args: Args) -> saac.ACER:
    segment = args.n_envs * args.n_steps
    return saac.ACER(
        variant, vec_env(args), n_steps=args.n_steps, replay_ratio=float(args.replays), replay_start=segment,
        buffer_size=8 * segment, seed=args.seed, device="cpu",
        policy_kwargs=dict(latent_dim=args.latent_dim, lstm=args.lstm),
    )  # fmt: skip


def updates(m: saac.ACER, args: Args) -> Callable[[], None]:
    """``iterations`` x (one on-policy update + ``replays`` replayed updates)."""
    rng = np.random.default_rng(args.seed)
    buf = m.replay_buffer

    def run() -> None:
        m.policy.set_training_mode(True)
        for _ in range(args.iterations):
            m.update(buf.latest(), on_policy=True)
            for _ in range(args.replays):
                m.update(buf.sample(rng), on_policy=False)

    return run


def iterations(m: saac.ACER, args: Args) -> Callable[[], None]:
    frames = args.iterations * args.n_steps * args.n_envs

    def run() -> None:
        m.replay_rng = np.random.default_rng(args.seed)  # the same Poisson counts in every round and row
        m.learn(frames, reset_num_timesteps=False)

    return run


def env_alone(args: Args) -> Callable[[], None]:
    env, rng = vec_env(args), np.random.default_rng(args.seed)
    env.reset()
    n = int(env.action_space.n)  # type: ignore[attr-defined]

    def run() -> None:
        for a in rng.integers(n, size=(args.iterations * args.n_steps, env.num_envs)):
            env.step(a)

    return run


def timed(run: Callable[[], None]) -> tuple[float, float]:
    """(wall seconds, process CPU seconds) of one call."""
    wall, cpu = time.perf_counter(), time.process_time()
    run()
    return time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    args = parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    frames = args.iterations * args.n_steps * args.n_envs
    models = {v: model(v, args) for v in VARIANTS}
    for m in models.values():  # warm-up: two segments in the buffer, the optimiser state built
        m.learn(2 * args.n_steps * args.n_envs)
    rows: dict[str, Callable[[], None]] = {f"{v} update": updates(m, args) for v, m in models.items()}
    rows |= {f"{v} iteration": iterations(m, args) for v, m in models.items()}
    rows["env.step alone"] = env_alone(args)
    walls: dict[str, list[float]] = {k: [] for k in rows}
    cpus: dict[str, list[float]] = {k: [] for k in rows}
    for _ in range(args.rounds):
        for k, run in rows.items():
            wall, cpu = timed(run)
            walls[k].append(wall)
            cpus[k].append(cpu)
    best = {k: min(v) for k, v in walls.items()}
    best_cpu = {k: min(v) for k, v in cpus.items()}
    n_updates = args.iterations * (1 + args.replays)
    drawn = np.random.default_rng(args.seed).poisson(args.replays, size=args.iterations)  # what each iteration row replays

    print(f"\nACER-family throughput, saac/CarRacing-v0 (3x80x80, paper conv trunk{', LSTM 512' if args.lstm else ''}), "
          f"{args.n_envs} envs x {args.n_steps} steps per segment, latent {args.latent_dim}, {args.replays} replays per "
          f"on-policy update (iteration rows: Poisson draws {drawn.tolist()}), {args.rounds} rounds x {args.iterations} iterations, "
          f"torch threads {torch.get_num_threads()}")  # fmt: skip
    print(
        f"{'row':<20} {'best ms':>9} {'median ms':>10} {'spread':>8} {'CPU ms':>9} {'per':>10} {'frames/s':>9} {'env share':>10}"
    )
    for k, v in walls.items():
        spread = (max(v) - min(v)) / min(v)
        per, n = ("update", n_updates) if k.endswith("update") else ("iteration", args.iterations)
        fps = "" if per == "update" else f"{frames / best[k]:.0f}"
        share = "" if per == "update" else f"{best['env.step alone'] / best[k]:.1%}"
        print(f"{k:<20} {best[k] / n * 1e3:>9.2f} {statistics.median(v) / n * 1e3:>10.2f} {spread:>7.1%} "
              f"{best_cpu[k] / n * 1e3:>9.2f} {per:>10} {fps:>9} {share:>10}")  # fmt: skip
    print(f"\n{'ratio (best rounds)':<28} {'wall':>7} {'CPU':>7} {'goal':>8}")
    checks = [
        ("SACER / ACER update", "SACER update", "ACER update", 1.05),
        ("NN-ACER / ACER update", "NN-ACER update", "ACER update", 1.05),
        ("SACER / ACER iteration", "SACER iteration", "ACER iteration", None),
        ("NN-ACER / ACER iteration", "NN-ACER iteration", "ACER iteration", None),
    ]
    for name, num, den, goal in checks:
        wall, cpu = best[num] / best[den], best_cpu[num] / best_cpu[den]
        verdict = "reported" if goal is None else ("ok" if cpu <= goal else "MISSED")
        goal_s = "" if goal is None else f"<= {goal}"
        print(f"{name:<28} {wall:>7.3f} {cpu:>7.3f} {goal_s:>8} {verdict}")
    share, cpu_share = best["env.step alone"] / best["ACER iteration"], best_cpu["env.step alone"] / best_cpu["ACER iteration"]
    print(f"\nACER iteration: {frames / best['ACER iteration']:.1f} frames/s against {frames / best['env.step alone']:.1f} "
          f"for the env alone: the env share is {share:.1%} of a training iteration ({cpu_share:.1%} in CPU time), "
          "the network and replay the rest")  # fmt: skip


if __name__ == "__main__":
    main()
