"""A short study trained twice, each run alone and then the same runs in groups, to show that
grouping (``saac.bench run --group R``, ``saac.group``) leaves the results' distribution as it
is: the test scores of the two folders, their IQMs with 95% bootstrap CIs and P(grouped > alone).

Both folders are ``saac.bench`` results folders of the same protocol (resumable: a second call
goes on where the first stopped), trained inline one task after another; the comparison is
written as a Markdown page (``--out``). A run's identity does not include the group size, so the
two folders hold the same runs (seeds, envs, budgets), trained one way and the other.

    python benchmarks/group_study.py --results results/group_check --out docs/results/group_check
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from saac.bench import RunOptions, from_preset, run
from saac.bench.runner import read_json, run_dir
from saac.cli import parse_dataclass_args
from saac.eval.aggregate import aggregate


@dataclass
class Args:
    preset: str = "minatar-study"
    """the protocol preset."""
    model: str = "A3C-LSTM"
    """the model trained both ways."""
    env: str = "saac/MinAtar-Breakout-v0"
    """the env."""
    runs: int = 5
    """runs (seeds) per folder."""
    frames: int = 200_000
    """frames per run."""
    group: int = 5
    """the group size of the grouped folder."""
    test_seeds: int = 10
    """test seeds per run (the preset's 10)."""
    results: str = "results/group_check"
    """where the two results folders go (``alone/``, ``grouped/``)."""
    out: str = "results/group_check/report"
    """where the comparison page goes (README.md, scores.csv)."""
    reps: int = 2000
    """bootstrap resamples of the CIs."""
    which: list[str] = field(default_factory=lambda: ["alone", "grouped"])
    """the folders to train in this call (the report reads both)."""


def scores(folder: Path, args: Args, group: int) -> tuple[np.ndarray, float]:
    """Each run's test score (the mean over its test seeds, MAP) and the folder's wall time: the
    runs' own, summed, where they trained alone; each group's once (its runs' longest) where
    they trained in groups of ``group`` (a grouped run's time is its group's)."""
    out, walls = [], []
    for r in range(args.runs):
        state = read_json(run_dir(folder, args.env, args.model, r) / "state.json")
        out.append(float(np.mean(state["tests"]["map"])))
        walls.append(float(state["wall_s"]))
    wall = sum(max(walls[i : i + group]) for i in range(0, len(walls), group))
    return np.array(out).reshape(-1, 1), wall


def main() -> None:
    args = parse_dataclass_args(Args, __doc__.splitlines()[0])
    torch.set_num_threads(1)
    cfg = from_preset(
        args.preset, envs=[args.env], models=[args.model], runs=args.runs, frames=args.frames, test_seeds=args.test_seeds
    )
    root = Path(args.results)
    for name in args.which:
        run(cfg, root / name, RunOptions(executor="inline", progress=False, group=args.group if name == "grouped" else 1))
    alone, wall_a = scores(root / "alone", args, 1)
    grouped, wall_g = scores(root / "grouped", args, args.group)
    agg = aggregate({"alone": alone, "grouped": grouped}, baseline="alone", reps=args.reps)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = ["run,alone,grouped", *(f"{r},{a!r},{g!r}" for r, (a, g) in enumerate(zip(alone[:, 0], grouped[:, 0])))]
    (out / "scores.csv").write_text("\n".join(rows) + "\n")
    overlap = agg.iqm["alone"].low <= agg.iqm["grouped"].high and agg.iqm["grouped"].low <= agg.iqm["alone"].high
    p = agg.improvement["grouped"]
    page = [
        f"# {args.model} on {args.env.split('/')[-1]}: each run alone and the same runs in groups of {args.group}",
        "",
        f"{args.runs} runs of the `{args.preset}` preset's {args.model}, {args.frames:,} frames each (not the preset's "
        f"{from_preset(args.preset).frames:,}: a short check of grouping, not a study of the model), trained twice into two "
        f"results folders of the same protocol: each run alone (`--group 1`) and the same runs (the same seeds) "
        f"in groups of {args.group} (`--group {args.group}`). Test score: the mean over the run's test seeds under MAP.",
        "",
        "| run | alone | grouped |",
        "|---:|---:|---:|",
        *(f"| {r} | {a:.2f} | {g:.2f} |" for r, (a, g) in enumerate(zip(alone[:, 0], grouped[:, 0]))),
        "",
        "| | IQM [95% CI] | wall time of the folder (s; one core) |",
        "|---|---|---:|",
        f"| alone | {agg.iqm['alone']} | {wall_a:.0f} |",
        f"| grouped | {agg.iqm['grouped']} | {wall_g:.0f} |",
        "",
        f"P(grouped > alone) = {p} ({agg.reps} bootstrap resamples). "
        + (
            "The two IQM intervals overlap and the probability's interval holds 0.5: the grouped runs' scores "
            "agree with the runs alone within their CIs."
            if overlap and p.low <= 0.5 <= p.high
            else "The intervals do not agree: the grouped runs' scores differ from the runs alone."
        ),
        "",
        "Reproduce (resumable; `--which grouped` trains one folder only):",
        "",
        "```sh",
        f"python benchmarks/group_study.py --preset {args.preset} --model {args.model} --env {args.env} --runs {args.runs} "
        f"--frames {args.frames} --group {args.group} --results {args.results} --out {args.out}",
        "```",
        "",
    ]
    (out / "README.md").write_text("\n".join(page))
    (out / "protocol.json").write_text(json.dumps(dataclasses.asdict(cfg), indent=1))
    print("\n".join(page))


if __name__ == "__main__":
    main()
