"""Many runs in one process (``saac.group``): frames per second per core of R runs trained as one
group against the same R runs trained one after another, whole training (env steps, acting,
replay or rollout, updates, callbacks), one torch thread; and the memory of a group.

Each model is built as ``saac.bench`` builds it for the preset (its settings, network and envs:
``ProtocolRun.new_model``; TensorBoard off), on MinAtar Breakout. A timed round trains every
row's runs for ``--frames`` frames each after an untimed warm-up past ``learning_starts`` (the
DQN family's first update); "separate, R" trains R such runs one after another, "group, R"
trains the same R runs as one group. Rows run in interleaved rounds (each row leading a round in
turn); the table prints frames/s per core (R x frames / wall seconds, one thread: one core) as
min / median / max over rounds, and the ratio group / separate of the medians (above 1: the
group trains more frames per core).

``--memory`` instead measures, each in a fresh process, the peak RSS of one run and of a group
of R after the same frames, and the size the replay buffers reach when full.

    python benchmarks/group_throughput.py --preset dqn --models DQN,SA-DQN,NN-DQN --runs 1,2,5,10
    python benchmarks/group_throughput.py --preset minatar-study --models A3C-LSTM,SA3C --runs 1,2,5,10
    python benchmarks/group_throughput.py --preset dqn --models SA-DQN --memory --runs 5
"""

from __future__ import annotations

import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from saac.bench import from_preset
from saac.bench.runner import ProtocolRun
from saac.cli import parse_dataclass_args
from saac.group import RunRandomness, group_for


@dataclass
class Args:
    preset: str = "dqn"
    """saac.bench preset whose settings and network the runs take."""
    models: list[str] = field(default_factory=lambda: ["DQN", "SA-DQN", "NN-DQN"])
    """the preset's models to time, one table row pair each per R."""
    runs: list[int] = field(default_factory=lambda: [1, 2, 5, 10])
    """the group sizes R."""
    env: str = "saac/MinAtar-Breakout-v0"
    """the game."""
    frames: int = 2000
    """frames per run per timed round."""
    learning_starts: int = 500
    """the DQN family's random frames before its first update (untimed warm-up; the preset's 5000 shortened)."""
    rounds: int = 3
    """interleaved timing rounds."""
    memory: bool = False
    """measure peak RSS of one run and of a group of each R (fresh processes) instead of throughput."""
    child: str | None = None
    """(internal) JSON of one memory measurement to run in this process."""


def parse_args() -> Args:
    return parse_dataclass_args(Args, __doc__.splitlines()[0])


def build(args: Args, model: str, runs: int, tmp: Path) -> tuple[list[Any], list[RunRandomness]]:
    """``runs`` models of ``model`` as the protocol builds them (runs 0 .. runs - 1), each with its
    generators captured right after it was built."""
    cfg = from_preset(args.preset, envs=[args.env], models=[model])
    if cfg.learning_starts is not None and cfg.learning_starts > args.learning_starts:
        cfg.learning_starts = args.learning_starts
    models, rngs = [], []
    for r in range(runs):
        run = ProtocolRun(cfg, args.env, model, r, tmp / f"{model}_{runs}_{r}")
        m = run.new_model(run.make_train_env())
        m.tensorboard_log = None  # timed without TensorBoard (its probe reads the model every probe_every iterations)
        models.append(m)
        rngs.append(RunRandomness.capture())
    return models, rngs


def warm(models: list[Any], rngs: list[RunRandomness]) -> int:
    """Trains past ``learning_starts`` (untimed); returns the frames trained."""
    start = int(getattr(models[0], "learning_starts", 0)) + 100
    group_for(models, rngs).learn(start)
    return start


def separate_round(models: list[Any], rngs: list[RunRandomness], frames: int) -> float:
    t = time.perf_counter()
    for m, rng in zip(models, rngs):
        with rng.active():
            m.learn(frames, reset_num_timesteps=False)
    return time.perf_counter() - t


def group_round(models: list[Any], rngs: list[RunRandomness], frames: int) -> float:
    t = time.perf_counter()
    group_for(models, rngs).learn(frames, reset_num_timesteps=False)
    return time.perf_counter() - t


def throughput(args: Args) -> None:
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        rows: dict[str, tuple[int, Any, list[Any], list[RunRandomness]]] = {}
        for model in args.models:
            for runs in args.runs:
                for kind, fn in (("separate", separate_round), ("group", group_round)):
                    ms, rngs = build(args, model, runs, tmp)
                    warm(ms, rngs)
                    rows[f"{model} {kind} R={runs}"] = (runs, fn, ms, rngs)
        times: dict[str, list[float]] = {k: [] for k in rows}
        names = list(rows)
        for i in range(args.rounds):
            for name in names[i % len(names) :] + names[: i % len(names)]:  # each row leads a round in turn
                runs, fn, ms, rngs = rows[name]
                times[name].append(runs * args.frames / fn(ms, rngs, args.frames))
    print(
        f"\n{args.preset} on {args.env}: frames/s per core (1 torch thread), {args.frames} frames per run per round, "
        f"{args.rounds} interleaved rounds"
    )
    print(f"{'row':<28} {'min':>8} {'median':>8} {'max':>8}")
    for k, t in times.items():
        print(f"{k:<28} {min(t):>8.0f} {statistics.median(t):>8.0f} {max(t):>8.0f}")
    print(f"\n{'model':<12} {'R':>3} {'group / separate (medians)':>28} {'(min..max of rounds)':>22}")
    for model in args.models:
        for runs in args.runs:
            s, g = times[f"{model} separate R={runs}"], times[f"{model} group R={runs}"]
            pairs = [gi / si for gi, si in zip(g, s)]
            print(
                f"{model:<12} {runs:>3} {statistics.median(g) / statistics.median(s):>28.2f} "
                f"{min(pairs):>10.2f}..{max(pairs):<10.2f}"
            )


def buffer_bytes(m: Any) -> int:
    """What the model's replay buffer holds when full (its arrays' sizes; 0 without one)."""
    buf = getattr(m, "replay_buffer", None)
    if buf is None:
        return 0
    return sum(v.nbytes for v in vars(buf).values() if hasattr(v, "nbytes"))


def child(spec: dict[str, Any]) -> None:
    args = Args(**spec["args"])
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as d:
        models, rngs = build(args, spec["model"], spec["runs"], Path(d))
        if spec["group"]:
            group_for(models, rngs).learn(args.frames)
        else:
            models[0].learn(args.frames)
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        print(json.dumps({"rss": rss, "buffer_full": buffer_bytes(models[0])}))


def memory(args: Args) -> None:
    plain = {k: v for k, v in vars(args).items() if k not in ("child", "memory")}

    def measure(model: str, runs: int, group: bool) -> dict[str, int]:
        spec = json.dumps({"args": plain, "model": model, "runs": runs, "group": group})
        out = subprocess.run([sys.executable, __file__, "--child", spec], check=True, capture_output=True, text=True)
        return json.loads(out.stdout.strip().splitlines()[-1])

    print(f"\n{args.preset} on {args.env}: peak RSS after {args.frames} frames per run (fresh processes)")
    print(
        f"{'model':<12} {'R':>3} {'one run MiB':>12} {'group MiB':>10} {'group / (R x one)':>18} {'buffer full, per run MiB':>25}"
    )
    for model in args.models:
        one = measure(model, 1, False)
        for runs in args.runs:
            g = measure(model, runs, True)
            print(
                f"{model:<12} {runs:>3} {one['rss'] / 2**20:>12.0f} {g['rss'] / 2**20:>10.0f} "
                f"{g['rss'] / (runs * one['rss']):>18.2f} {one['buffer_full'] / 2**20:>25.0f}"
            )


def main() -> None:
    args = parse_args()
    if args.child is not None:
        child(json.loads(args.child))
    elif args.memory:
        memory(args)
    else:
        throughput(args)


if __name__ == "__main__":
    main()
