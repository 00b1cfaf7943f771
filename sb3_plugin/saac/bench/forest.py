"""Every study's answer in one figure: the probability of improvement of each stochastic-activation
variant over its rival (and of the DQN family's other explorers over its controls), with its 95%
CI, one row per comparison, grouped by family: a forest plot made from the committed results
folders' ``aggregate.csv`` (and the noise sweep's ``sweep.csv``), so that it stays true to them.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from saac.bench.runner import write_atomic


@dataclass(frozen=True)
class Comparison:
    """One row: ``model`` against ``baseline``, read from ``<folder>/<sub>/aggregate.csv`` (or,
    for the sweep, the row ``model`` of ``<folder>/sweep.csv``)."""

    family: str
    study: str
    folder: str
    sub: str
    model: str
    baseline: str


COMPARISONS: tuple[Comparison, ...] = (
    Comparison("A3C family", "MinAtar, 2M frames, s = 4", "minatar_s4_2m", "", "SA3C", "A3C-LSTM"),
    Comparison("A3C family", "MinAtar, 2M frames, s = 4", "minatar_s4_2m", "", "FSA3C", "A3C-LSTM"),
    Comparison("A3C family", "MinAtar, 2M frames, s = 4", "minatar_s4_2m", "", "HPA3C", "A3C-LSTM"),
    Comparison("A3C family", "MinAtar, 2M frames, s = 4", "minatar_s4_2m", "vs_nn_a3c", "SA3C", "NN-A3C"),
    Comparison("A3C family", "noise sweep, s = 2", "sweep", "", "SA3C s=2", "A3C-LSTM"),
    Comparison("A3C family", "noise sweep, s = 3", "sweep", "", "SA3C s=3", "A3C-LSTM"),
    Comparison("A3C family", "noise sweep, s = 6", "sweep", "", "SA3C s=6", "A3C-LSTM"),
    Comparison("DDPG family", "MountainCar + LunarLander", "ddpg_explore", "", "SDDPG", "DDPG"),
    Comparison("DDPG family", "MountainCar + LunarLander", "ddpg_explore", "vs_td3", "SA-TD3", "TD3"),
    Comparison("ACER family", "MinAtar, 2M frames, t_max 5", "acer_minatar_t5", "", "SACER", "ACER"),
    Comparison("ACER family", "MinAtar, 2M frames, t_max 5", "acer_minatar_t5", "vs_nn_acer", "SACER", "NN-ACER"),
    Comparison("DQN family", "MinAtar, 150k frames", "minatar_dqn", "", "SA-DQN", "DQN"),
    Comparison("DQN family", "MinAtar, 150k frames", "minatar_dqn", "vs_nn_dqn", "SA-DQN", "NN-DQN"),
    Comparison("DQN family", "MinAtar, 150k frames, controls", "minatar_dqn", "controls", "SA-DQN", "Greedy-DQN"),
    Comparison("DQN family", "MinAtar, 150k frames, controls", "minatar_dqn", "controls", "NN-DQN", "Greedy-DQN"),
    Comparison("DQN family", "MinAtar, 150k frames, controls", "minatar_dqn", "controls/vs_eps10k_dqn", "SA-DQN", "Eps10k-DQN"),
    Comparison("DQN family", "MinAtar, five games, 1M frames", "minatar_dqn5", "", "SA-DQN", "DQN"),
    Comparison("DQN family", "MinAtar, five games, 1M frames", "minatar_dqn5", "", "NN-DQN", "DQN"),
    Comparison("DQN family", "MinAtar, five games, 1M frames", "minatar_dqn5", "vs_greedy", "SA-DQN", "Greedy-DQN"),
    Comparison("DQN family", "MinAtar, five games, 1M frames", "minatar_dqn5", "vs_greedy", "NN-DQN", "Greedy-DQN"),
)
"""The rows of the figure, in order."""


def _row(results: Path, c: Comparison) -> dict[str, Any] | None:
    path = results / c.folder / c.sub / ("sweep.csv" if c.folder == "sweep" else "aggregate.csv")
    if not path.exists():
        return None
    for r in csv.DictReader(io.StringIO(path.read_text())):
        if r["model"] == c.model and r.get("baseline", c.baseline) == c.baseline and r["p_improvement"] != "":
            runs = int(r["n_runs"]) if "n_runs" in r else len(r["runs"].split(";"))
            return {"family": c.family, "study": c.study, "comparison": f"{c.model.split(' ')[0]} > {c.baseline}",
                    "p": float(r["p_improvement"]), "low": float(r["p_low"]), "high": float(r["p_high"]), "runs": runs,
                    "folder": f"{c.folder}/{c.sub}".rstrip("/")}  # fmt: skip
    return None


def forest_rows(results: str | Path) -> list[dict[str, Any]]:
    """The rows of :data:`COMPARISONS` found under ``results`` (``docs/results``); missing ones are left out."""
    return [r for c in COMPARISONS if (r := _row(Path(results), c)) is not None]


def verdict(row: dict[str, Any]) -> str:
    """What the CI says: the variant ahead, behind, or not resolved (the CI holds 0.5)."""
    if row["low"] > 0.5:
        return "ahead"
    if row["high"] < 0.5:
        return "behind"
    return "level (CI holds 0.5)"


def forest_table(rows: list[dict[str, Any]]) -> str:
    lines = ["| family | comparison | study | runs | P(X > Y) [95% CI] | reads |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['family']} | {r['comparison']} | {r['study']} | {r['runs']} | "
                     f"{r['p']:.2f} [{r['low']:.2f}, {r['high']:.2f}] | {verdict(r)} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def plot_forest(rows: list[dict[str, Any]], path: Path) -> None:
    """The forest plot: one row per comparison, grouped by family (top to bottom), the point the
    probability of improvement, the bar its 95% CI, the line at 0.5 "no difference"."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels, ys, y, last = [], [], 0.0, None
    for r in rows:
        if r["family"] != last:
            y += 0.6 if last is not None else 0.0
            last = r["family"]
        ys.append(-y)
        labels.append(f"{r['comparison']}  ({r['study']})")
        y += 1.0
    fig, ax = plt.subplots(figsize=(8.5, 0.42 * len(rows) + 1.3))
    colours = {"ahead": "tab:green", "behind": "tab:red"}
    for r, yy in zip(rows, ys, strict=True):
        c = colours.get(verdict(r), "tab:gray")
        ax.errorbar(r["p"], yy, xerr=[[r["p"] - r["low"]], [r["high"] - r["p"]]], fmt="o", color=c, capsize=3)
    ax.axvline(0.5, color="black", linewidth=0.8, linestyle="--")
    ax.set_yticks(ys, labels, fontsize=8)
    families, seen = [], set()
    for r, yy in zip(rows, ys, strict=True):
        if r["family"] not in seen:
            seen.add(r["family"])
            families.append((r["family"], yy))
    for name, yy in families:
        ax.text(1.01, yy, name, transform=ax.get_yaxis_transform(), fontsize=8, va="center", weight="bold")
    ax.set_xlim(0.0, 1.0)
    ax.set_xlabel("P(X > Y), the probability of improvement, with its 95% bootstrap CI (rliable)")
    ax.set_title("Does the variant beat its rival? Every study, at CPU scale", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


def forest(results: str | Path, out: str | Path | None = None) -> str:
    """Writes ``forest.png``, ``forest.md`` and ``forest.csv`` into ``out`` (default ``results``)
    from the committed folders under ``results``; returns the Markdown table."""
    results = Path(results)
    out = Path(out) if out is not None else results
    rows = forest_rows(results)
    if not rows:
        raise ValueError(f"no study of saac.bench.forest.COMPARISONS found under {str(results)!r}")
    table = forest_table(rows)
    buf = io.StringIO()
    w = csv.DictWriter(buf, list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "forest.md", "# Every study's probability of improvement\n\n" + table)
    write_atomic(out / "forest.csv", buf.getvalue())
    plot_forest(rows, out / "forest.png")
    return table


__all__ = ["COMPARISONS", "Comparison", "forest", "forest_rows", "forest_table", "verdict"]
