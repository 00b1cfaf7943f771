"""``python -m saac.bench sweep``: how much noise, across results folders that differ in ``neg_log_var``.

A noise sweep runs one results folder per s (``--neg-log-var``; a folder's settings are fixed,
so each s has its own), the deterministic baseline in one of them. :func:`sweep_report` reads the
folders and puts the stochastic-activation model at each s beside the baseline (s = infinity,
sigma = 0):

- the IQM of normalised scores with 95% stratified bootstrap CIs and P(X > baseline) per s
  (``saac.eval.aggregate``: min-max per env between a uniform-random policy and the best run of
  any folder), and each env's mean test score with its CI;
- the *policy disagreement* per s: the share of the steps of a test episode (the best
  checkpoint's, on the first test seed; ``probes/votes.npz``) at which the greedy actions of
  ``variance_samples`` sampled activations are not all the same;
- ``sweep.md``, ``sweep.csv`` and ``sweep.png`` (IQM, per-env scores and disagreement against
  sigma, the baseline as the sigma = 0 point).

The folders must agree on every setting but ``neg_log_var`` (and the models, envs and runs),
and hold one s each.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from saac.bench.report import RunRecord, collect, table_scheme
from saac.bench.runner import make_env, read_json, write_atomic, write_json
from saac.defaults import PAPER_A3C
from saac.eval.aggregate import (
    BOOTSTRAP_REPS,
    RANDOM_SCORES,
    Aggregate,
    Interval,
    ScoreMatrix,
    aggregate,
    min_max_bounds,
    normalise,
    png_bytes,
    random_scores,
    score_matrix,
    seeded_global_rng,
)

DEFAULT_NEG_LOG_VAR = PAPER_A3C.neg_log_var
"""The SA layer's s when a folder's config gives none (``neg_log_var`` null): the layers' default, 6."""
IGNORED = ("neg_log_var", "models", "envs", "runs")
"""Settings the folders of one sweep may differ in."""


@dataclass
class SweepPoint:
    """One s of the sweep (``s`` None: the deterministic baseline, sigma 0)."""

    label: str
    s: float | None
    folder: Path
    runs: tuple[int, ...]
    iqm: Interval
    improvement: Interval | None
    per_env: dict[str, Interval]
    disagreement: Interval | None
    """share of test-episode steps where the sampled greedy actions differ (None: no votes probed)."""

    @property
    def sigma(self) -> float:
        return 0.0 if self.s is None else math.exp(-self.s / 2)


@dataclass
class SweepReport:
    points: list[SweepPoint]
    markdown: str
    files: list[Path] = field(default_factory=list)


def _mean_ci(values: np.ndarray, reps: int, seed: int) -> Interval:
    """Mean over runs with its 95% bootstrap CI (rliable's, resampling runs)."""
    from rliable import library

    x = np.asarray(values, dtype=np.float64).reshape(-1, 1)
    with seeded_global_rng(seed):
        points, cis = library.get_interval_estimates({"x": x}, lambda a: np.array([a.mean()]), reps=reps)
    return Interval(float(points["x"][0]), float(cis["x"][0, 0]), float(cis["x"][1, 0]))


def disagreement(run: RunRecord) -> float | None:
    """The share of probed steps whose sampled greedy actions are not all equal (``votes.npz``)."""
    path = run.dir / "probes" / "votes.npz"
    if not path.exists():
        return None
    votes = np.load(path)["votes"]
    if votes.size == 0:
        return None
    return float((votes != votes[:, :1]).any(axis=1).mean())


def _settings(cfg: Any) -> dict[str, Any]:
    return {k: v for k, v in cfg.identity().items() if k not in IGNORED}


def sweep_report(
    folders: Sequence[str | Path],
    out: str | Path,
    model: str = "SA3C",
    baseline: str = "A3C-LSTM",
    *,
    reps: int = BOOTSTRAP_REPS,
    seed: int = 0,
    plots: bool = True,
) -> SweepReport:
    """Reads ``folders`` (one s each), writes ``sweep.md``, ``sweep.csv`` and (``plots``)
    ``sweep.png`` into ``out`` and returns the points, the baseline's last. Raises ValueError
    for folders that differ in other settings, repeat an s, or lack ``model``; the baseline's
    runs come from the first folder that has them."""
    if not folders:
        raise ValueError("give at least one results folder (one per neg_log_var)")
    loaded = _read_folders(folders)
    first_cfg = loaded[0][1]
    labelled, points_meta, base_dir = _label_runs(loaded, model, baseline)
    # the relabelled runs ("SA3C s=4") take their model's Table 2 scheme
    schemes = {(r.env, r.model): table_scheme(first_cfg, r.model if r.model == baseline else model, r.env) for r in labelled}
    matrix = score_matrix(labelled, schemes)
    missing = [label for label, _, _ in points_meta if label not in matrix.scores]
    if missing:
        raise ValueError(f"no run tested on every env yet for {missing}: nothing to compare")
    cache_path = base_dir / RANDOM_SCORES
    cached = read_json(cache_path) if cache_path.exists() else None
    rand, cache = random_scores(first_cfg, matrix.envs, make_env, cached)
    bounds = min_max_bounds(matrix, rand)
    norm = normalise(matrix, bounds)
    agg = aggregate(norm, baseline, reps=reps, seed=seed)
    points = _points(points_meta, labelled, matrix, agg, reps, seed)
    markdown = _markdown(points, matrix.envs, baseline, bounds, reps, seed, first_cfg)
    out = Path(out)
    files = [out / "sweep.md", out / "sweep.csv"]
    write_atomic(files[0], markdown)
    write_atomic(files[1], _csv(points, matrix.envs))
    if plots:
        files.append(out / "sweep.png")
        write_atomic(files[-1], plot_sweep(points, matrix.envs, baseline, model))
    if cache != cached:  # rewritten only when something was played
        write_json(cache_path, cache)
    return SweepReport(points, markdown, files)


def _read_folders(folders: Sequence[str | Path]) -> list[tuple[Path, Any, list[RunRecord]]]:
    """``(folder, config, runs)`` of each folder; ValueError where one differs from the first in a
    setting other than ``IGNORED``."""
    loaded = [(Path(f), *collect(Path(f))[:2]) for f in folders]
    first_dir, first_cfg, _ = loaded[0]
    for d, cfg, _ in loaded[1:]:
        a, b = _settings(first_cfg), _settings(cfg)
        diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        if diff:
            raise ValueError(
                f"{str(d)!r} and {str(first_dir)!r} differ in {diff}: a sweep's folders may differ only in neg_log_var"
            )
    return loaded


def _label_runs(
    loaded: list[tuple[Path, Any, list[RunRecord]]], model: str, baseline: str
) -> tuple[list[RunRecord], list[tuple[str, float | None, Path]], Path]:
    """The runs of ``model`` relabelled by their folder's s (``SA3C s=4``) and the baseline's runs of
    the first folder that has them; the points ``(label, s, folder)``, the largest s first and the
    baseline (s None) last; the baseline's folder. ValueError for an s held twice, a folder
    without ``model``, or no baseline."""
    labelled: list[RunRecord] = []
    points_meta: list[tuple[str, float | None, Path]] = []
    seen: dict[float, Path] = {}
    base_dir: Path | None = None
    for d, cfg, records in loaded:
        s = float(cfg.neg_log_var if cfg.neg_log_var is not None else DEFAULT_NEG_LOG_VAR)
        if s in seen:
            raise ValueError(f"{str(d)!r} and {str(seen[s])!r} both hold s = {s:g}; give one folder per neg_log_var")
        seen[s] = d
        mine = [r for r in records if r.model == model]
        if not mine:
            raise ValueError(f"{str(d)!r} holds no run of {model!r}; its models: {sorted({r.model for r in records})}")
        label = f"{model} s={s:g}"
        labelled += [RunRecord(r.env, label, r.run, r.dir, r.state) for r in mine]
        points_meta.append((label, s, d))
        if base_dir is None and any(r.model == baseline for r in records):
            base_dir = d
            labelled += [r for r in records if r.model == baseline]
    if base_dir is None:
        raise ValueError(f"no folder holds the baseline {baseline!r}")
    points_meta.sort(key=lambda p: -(p[1] or 0.0))  # largest s (least noise) first
    points_meta.append((baseline, None, base_dir))
    return labelled, points_meta, base_dir


def _points(
    points_meta: list[tuple[str, float | None, Path]],
    labelled: list[RunRecord],
    matrix: ScoreMatrix,
    agg: Aggregate,
    reps: int,
    seed: int,
) -> list[SweepPoint]:
    """Each point's runs used, IQM, P(X > baseline), per-env mean score and policy disagreement,
    each with its 95% CI."""
    by_label: dict[str, list[RunRecord]] = {}
    for r in labelled:
        by_label.setdefault(r.model, []).append(r)
    points = []
    for label, s_point, d in points_meta:
        used = set(matrix.runs[label])
        runs = [r for r in by_label[label] if r.run in used]
        per_env = {e: _mean_ci(matrix.scores[label][:, j], reps, seed) for j, e in enumerate(matrix.envs)}
        shares = [x for x in (disagreement(r) for r in runs) if x is not None]
        share = _mean_ci(np.array(shares), reps, seed) if shares else None
        improvement = agg.improvement.get(label)
        points.append(SweepPoint(label, s_point, d, matrix.runs[label], agg.iqm[label], improvement, per_env, share))
    return points


def _cell(x: Interval | None, digits: int = 3) -> str:
    return "—" if x is None else f"{x.point:.{digits}f} [{x.low:.{digits}f}, {x.high:.{digits}f}]"


def _markdown(points: list[SweepPoint], envs: Sequence[str], baseline: str, bounds: Any, reps: int, seed: int,
              cfg: Any) -> str:  # fmt: skip
    head = "| model | s | sigma | runs | IQM [95% CI] | P(X > " + baseline + ") [95% CI] | disagreement [95% CI] | "
    head += " | ".join(f"{e} mean [95% CI]" for e in envs) + " |"
    lines = [
        "# How much noise: the sweep",
        "",
        f"{len(points) - 1} noise level(s) and the deterministic {baseline} (s = infinity, sigma = 0); scores are test "
        f"scores under each model's Table 2 scheme, the mean over {cfg.test_seeds} test seeds, one per (run, env); IQM of "
        f"scores normalised per env (min-max between a uniform-random policy and the best run of any folder) with 95% "
        f"stratified bootstrap CIs ({reps} resamples, np.random seeded with {seed}). Disagreement: the share of the "
        f"steps of a test episode (the best checkpoint, the first test seed) at which the greedy actions of "
        f"{cfg.variance_samples} sampled activations are not all the same, mean over runs.",
        "",
        head,
        "|" + "---|" * (7 + len(envs)),
    ]
    for p in points:
        s = "∞" if p.s is None else f"{p.s:g}"
        cells = [p.label, s, f"{p.sigma:.3f}", str(len(p.runs)), _cell(p.iqm), _cell(p.improvement), _cell(p.disagreement)]
        cells += [_cell(p.per_env[e], 2) for e in envs]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "| env | low | high | source |", "|---|---|---|---|"]
    lines += [f"| {e} | {bounds[e].low:.4g} | {bounds[e].high:.4g} | {bounds[e].source} |" for e in envs]
    lines += ["", "Folders: " + "; ".join(f"{p.label}: {p.folder.name}" for p in points) + "."]
    return "\n".join(lines) + "\n"


def _csv(points: list[SweepPoint], envs: Sequence[str]) -> str:
    cols = ["model", "s", "sigma", "runs", "iqm", "iqm_low", "iqm_high", "p_improvement", "p_low", "p_high",
            "disagreement", "disagreement_low", "disagreement_high"]  # fmt: skip
    cols += [f"{e}:{k}" for e in envs for k in ("mean", "low", "high")]
    rows = [",".join(cols)]
    for p in points:
        vals: list[Any] = [p.label, "inf" if p.s is None else repr(p.s), repr(p.sigma), ";".join(map(str, p.runs))]
        for x in (p.iqm, p.improvement, p.disagreement, *(p.per_env[e] for e in envs)):
            vals += ["", "", ""] if x is None else [repr(x.point), repr(x.low), repr(x.high)]
        rows.append(",".join(str(v) for v in vals))
    return "\n".join(rows) + "\n"


def _env_score(p: SweepPoint, env: str) -> Interval:
    return p.per_env[env]


def plot_sweep(points: list[SweepPoint], envs: Sequence[str], baseline: str, model: str) -> bytes:
    """IQM, each env's mean score and the disagreement against sigma, with 95% CIs as error bars;
    the baseline at sigma = 0 (a hollow marker)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    getters: list[tuple[str, Callable[[SweepPoint], Interval | None]]] = [("IQM of normalised score", lambda p: p.iqm)]
    getters += [(f"{e}: mean test score", functools.partial(_env_score, env=e)) for e in envs]
    getters += [("policy disagreement (share of steps)", lambda p: p.disagreement)]
    panels = getters
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.4), squeeze=False)
    order = sorted(points, key=lambda p: p.sigma)  # the baseline (sigma 0) first, evenly spaced by rank
    labels = [f"0\n{baseline}" if p.s is None else f"{p.sigma:.2f}\ns={p.s:g}" for p in order]
    for ax, (title, get) in zip(axes[0], panels):
        for i, p in enumerate(order):
            x = get(p)
            if x is None:
                continue
            is_base = p.s is None
            ax.errorbar([i], [x.point], yerr=[[x.point - x.low], [x.high - x.point]], fmt="o", capsize=3,
                        mfc="white" if is_base else None, color="black" if is_base else "C0")  # fmt: skip
        drawn = [(i, x.point) for i, p in enumerate(order) if p.s is not None and (x := get(p)) is not None]
        if drawn:
            ax.plot(*zip(*drawn), color="C0", alpha=0.5)
        ax.set_xticks(range(len(order)), labels, fontsize=7)
        ax.set(xlabel=f"sigma of {model}'s activation noise (by rank)", title=title)
        ax.title.set_fontsize(9)
    fig.tight_layout()
    return png_bytes(fig)


__all__ = ["DEFAULT_NEG_LOG_VAR", "SweepPoint", "SweepReport", "disagreement", "plot_sweep", "sweep_report"]
