"""The batch as a studied choice of the ``minatar`` preset: A3C-LSTM on one MinAtar game at 16 and
at 64 native envs over learning rates and t_max, scored at equal frames and at equal wall time.

Each (config, seed) trains RecurrentA2C A3C-LSTM with the preset's network (MinAtar's trunk,
LSTMCell and heads 128, gamma 0.99) on ``saac.MinAtarVecEnv`` and records, after every update,
the frames, the wall time and the mean return of the last 100 training episodes (the score of
the preset's first sweep). A config is ``n_envs:learning_rate:t_max``. The first config is the
reference: every config is scored at the reference's frames (``frames``) and at the reference's
median wall time (the wide configs train ``wide_frames`` so that they reach it). Runs go
``processes`` at a time; the curves land in ``--out`` as one CSV per run, the table in
``--out/sweep.md``.

    python benchmarks/minatar_batch_sweep.py --game Breakout --seeds 0,1 --out docs/results/minatar_batch
"""

from __future__ import annotations

import csv
import multiprocessing as mp
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

import saac
from saac import validation
from saac.bench.config import PRESETS
from saac.cli import parse_dataclass_args
from saac.envs.minatar import GAMES

PRESET = PRESETS["minatar"]


@dataclass
class Args:
    game: str = "Breakout"
    """MinAtar game."""
    configs: str = "16:1e-3:5,64:1e-3:5,64:2e-3:5,64:4e-3:5,64:1e-3:20,64:2e-3:20,64:5e-4:20"
    """n_envs:learning_rate:t_max, comma-separated; the first is the reference."""
    seeds: str = "0,1"
    """seeds, comma-separated."""
    frames: int = 400_000
    """the reference's budget, and the frames at which every config is scored."""
    wide_frames: int = 1_200_000
    """budget of the other configs (enough to reach the reference's wall time)."""
    processes: int = 2
    """runs trained at once (one torch thread each)."""
    out: str = "results/minatar_batch"
    """folder of the curves and the table."""
    report_only: bool = False
    """only tabulate the curves already in --out (configs without curves are listed as not run)."""


class Curve(BaseCallback):
    """(frames, wall seconds, mean return of the last 100 training episodes) after every rollout."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[tuple[int, float, float]] = []
        self.returns: deque[float] = deque(maxlen=100)
        self.t0 = time.perf_counter()

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:
                self.returns.append(info["episode"]["r"])
        return True

    def _on_rollout_end(self) -> None:
        score = float(np.mean(self.returns)) if self.returns else float("nan")
        self.rows.append((self.num_timesteps, time.perf_counter() - self.t0, score))


def train(job: tuple[str, str, int, int, str]) -> Path:
    game, config, seed, frames, out = job
    torch.set_num_threads(1)
    n_envs, lr, t_max = config.split(":")
    env = saac.MinAtarVecEnv(game, int(n_envs))
    model = saac.RecurrentA2C(
        "A3C-LSTM", env, learning_rate=float(lr), n_steps=int(t_max), gamma=PRESET["gamma"], seed=seed,
        policy_kwargs=dict(features_extractor_class=saac.MinAtarTrunk, lstm_hidden_size=PRESET["lstm_hidden_size"],
                           head_dim=PRESET["head_dim"]),
    )  # fmt: skip
    curve = Curve()
    model.learn(frames, callback=curve)
    path = Path(out) / f"{config.replace(':', '_')}_seed{seed}.csv"
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frames", "wall_s", "score_last100"])
        w.writerows(curve.rows)
    return path


def read(path: Path) -> np.ndarray:
    with path.open() as f:
        return np.array([[float(x) for x in row] for row in list(csv.reader(f))[1:]])


def at(curve: np.ndarray, column: int, value: float) -> float:
    """The score of the last row whose ``column`` (0 frames, 1 wall) is <= value."""
    rows = curve[curve[:, column] <= value]
    return float(rows[-1, 2]) if len(rows) else float("nan")


def main() -> None:
    args = parse_dataclass_args(Args, __doc__.splitlines()[0])
    validation.choice("game", args.game, tuple(GAMES))
    configs, seeds = args.configs.split(","), [int(s) for s in args.seeds.split(",")]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [
        (args.game, c, s, args.frames if i == 0 else args.wide_frames, str(out)) for i, c in enumerate(configs) for s in seeds
    ]
    if args.report_only:
        paths = [out / f"{j[1].replace(':', '_')}_seed{j[2]}.csv" for j in jobs]
    else:
        with mp.get_context("spawn").Pool(args.processes) as pool:
            paths = pool.map(train, jobs, chunksize=1)
    curves = {(j[1], j[2]): read(p) for j, p in zip(jobs, paths) if p.exists()}
    ref_wall = float(np.median([curves[(configs[0], s)][-1, 1] for s in seeds]))
    lines = [
        f"A3C-LSTM on saac/MinAtar-{args.game}-v0, the minatar preset's network, seeds {args.seeds}; score: mean "
        f"return of the last 100 training episodes; equal wall time: {ref_wall:.0f} s, the reference's median "
        f"(runs {args.processes} at a time, one torch thread each)",
        "",
        f"| n_envs | lr | t_max | score at {args.frames:,} frames | score at {ref_wall:.0f} s | frames at {ref_wall:.0f} s | frames/s |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in configs:
        n, lr, t = c.split(":")
        cs = [curves[(c, s)] for s in seeds if (c, s) in curves]
        if not cs:
            lines.append(f"| {n} | {lr} | {t} | not run | not run | | |")
            continue
        eq_f = [at(x, 0, args.frames) for x in cs]
        eq_w = [at(x, 1, ref_wall) for x in cs]
        fr_w = [x[x[:, 1] <= ref_wall][-1, 0] if (x[:, 1] <= ref_wall).any() else 0 for x in cs]
        fps = [x[-1, 0] / x[-1, 1] for x in cs]
        lines.append(
            f"| {n} | {lr} | {t} | {' / '.join(f'{v:.2f}' for v in eq_f)} | {' / '.join(f'{v:.2f}' for v in eq_w)} | "
            f"{np.mean(fr_w):,.0f} | {np.mean(fps):,.0f} |"
        )
    text = "\n".join(lines) + "\n"
    (out / "sweep.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
