"""What training R runs of ``saac.RecurrentA2C`` as one group saves on MinAtar: training frames per
second of R runs one after the other ("alone") against the same R runs as one
``saac.group.RecurrentA2CGroup`` ("group"), one process, one table.

The runs are the ``minatar-study`` preset's (its ``variant``: MinAtar's trunk, the 128-wide LSTM
and SA layer, its n_envs, n_steps, learning rate, gamma, GAE lambda and noise), each on its own
native MinAtar env with its own seed. One round trains every run ``frames`` more frames, alone
(each run's ``learn`` in turn) and grouped (one ``learn`` of the group); the rows take turns
leading a round. Frames per second count every run's frames; the ratio group / alone is from the
medians (above 1: grouping saves). One torch thread: the per-run process of a study.

    python benchmarks/recurrent_group_throughput.py --runs 5 --rounds 3 --frames 8000
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import torch

import saac
from saac.bench.config import from_preset, model_spec, policy_kwargs_of
from saac.cli import parse_dataclass_args
from saac.group import RunRandomness, group_for


@dataclass
class Args:
    game: str = "Breakout"
    """MinAtar game (saac/MinAtar-<game>-v0)."""
    variant: str = "SA3C"
    """the model of the preset to train (A3C-LSTM, SA3C, FSA3C, HPA3C, NN-A3C)."""
    runs: int = 5
    """runs R (seeds 0 .. R-1)."""
    frames: int = 8000
    """frames per run per round."""
    rounds: int = 3
    """timing rounds."""
    threads: int = 1
    """torch threads."""


def build(args: Args, seed: int) -> saac.RecurrentA2C:
    """Run ``seed`` as the ``minatar-study`` preset trains it (``Run.new_model``'s recurrent branch)."""
    c = from_preset("minatar-study")
    env_id = f"saac/MinAtar-{args.game}-v0"
    return saac.RecurrentA2C(
        args.variant, saac.MinAtarVecEnv(env_id, c.n_envs, seed=seed), learning_rate=c.learning_rate, n_steps=c.n_steps,
        gamma=c.gamma, gae_lambda=c.gae_lambda, ent_coef=c.ent_coef, vf_coef=c.vf_coef, max_grad_norm=c.max_grad_norm,
        clip_reward=c.clip_reward, loss_norm=c.loss_norm, seed=seed,
        policy_kwargs=policy_kwargs_of(c, model_spec(args.variant), env_id),
    )  # fmt: skip


def rows(args: Args) -> dict[str, Callable[[], float]]:
    alone, alone_rng = [], []
    grouped, grouped_rng = [], []
    for seed in range(args.runs):
        alone.append(build(args, seed))
        alone_rng.append(RunRandomness.capture())
        grouped.append(build(args, seed))
        grouped_rng.append(RunRandomness.capture())
    group = group_for(grouped, grouped_rng)
    done = {"alone": 0, "group": 0}

    def run_alone() -> float:
        t = time.perf_counter()
        for m, rng in zip(alone, alone_rng):
            with rng.active():
                m.learn(args.frames, reset_num_timesteps=done["alone"] == 0)
        done["alone"] += 1
        return time.perf_counter() - t

    def run_group() -> float:
        t = time.perf_counter()
        group.learn(args.frames, reset_num_timesteps=done["group"] == 0)
        done["group"] += 1
        return time.perf_counter() - t

    return {"alone": run_alone, "group": run_group}


def main() -> None:
    args = parse_dataclass_args(Args, __doc__.splitlines()[0])
    torch.set_num_threads(args.threads)
    timed = rows(args)
    times: dict[str, list[float]] = {k: [] for k in timed}
    names = list(timed)
    for i in range(args.rounds):
        for k in names[i % len(names) :] + names[: i % len(names)]:
            times[k].append(timed[k]())
    frames = args.runs * args.frames
    print(
        f"{args.variant} on MinAtar {args.game}, minatar-study network, R = {args.runs}, {args.frames} frames per run per round"
    )
    print(f"{'row':8s} {'frames/s min':>13s} {'median':>9s} {'max':>9s}")
    fps = {k: [frames / t for t in v] for k, v in times.items()}
    for k, v in fps.items():
        print(f"{k:8s} {min(v):13.0f} {statistics.median(v):9.0f} {max(v):9.0f}")
    ratios = [a / g for a, g in zip(times["alone"], times["group"])]
    print(
        f"group / alone: {statistics.median(fps['group']) / statistics.median(fps['alone']):.2f}x "
        f"(per round: {', '.join(f'{r:.2f}' for r in ratios)})"
    )


if __name__ == "__main__":
    main()
