"""``saac.bench report``: the paper's tables and figures from a results folder.

Table 2 (Best and Avg, protocol steps 4-5), Table 3 (MAP / 1 / 5 / 50 sampled activations),
Table 4's left half (median iteration of solving, when the config has ``solve_at``), the
DDPG family's behaviour-action std at the start and the end of training (``exploration``),
Fig. 2 (validation curves, median and interquartile range over runs), Fig. 3 (actions of 5
sampled policies at chosen states), Fig. 4 and 5 (value variance over 5 activation samples
along an episode at several training checkpoints, and at the last one).
"""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from saac import validation
from saac.bench.models import model_spec
from saac.bench.protocol import load_config, read_config, recorded_codes
from saac.bench.provenance import OtherCodeWarning, OtherMachineWarning, code_identity, cpu_kinds, describe, same_code
from saac.bench.runner import BEHAVIOUR_STATES, env_slug, make_env, read_json, row_solves, run_dir, write_atomic, write_json
from saac.eval.aggregate import BOOTSTRAP_REPS, RANDOM_SCORES, aggregate_report, png_bytes
from saac.eval.episodes import parse_scheme
from saac.eval.exploration import BEHAVIOUR_SAMPLES
from saac.eval.stats import BestAvg, best_and_avg, median_iqr


@dataclass
class RunRecord:
    """One run of a results folder: its key, folder and ``state.json``."""

    env: str
    model: str
    run: int
    dir: Path
    state: dict[str, Any]

    @property
    def history(self) -> list[dict[str, Any]]:
        return self.state.get("history", [])

    @property
    def tests(self) -> dict[str, list[float]]:
        return self.state.get("tests", {})


@dataclass
class Report:
    """The tables as Markdown, and every file written (``table4`` is empty without ``solve_at``)."""

    table2: str
    table3: str
    files: list[Path] = field(default_factory=list)
    table4: str = ""
    aggregate: str = ""
    """IQM, probability of improvement and performance profiles across runs x envs (rliable)."""
    exploration: str = ""
    """The DDPG family's behaviour-action std at the start and the end of training (empty without one)."""
    code: str = ""
    """Which code trained the runs and which made this report (``saac.bench.provenance``)."""
    unreadable: list[str] = field(default_factory=list)
    """Runs left out because their ``state.json`` could not be read (with ``skip_unreadable``)."""


class UnreadableRuns(ValueError):
    """Runs of a results folder whose ``state.json`` cannot be read (``report`` leaves them out
    only when asked to: ``skip_unreadable``)."""


def collect(results: Path) -> tuple[Any, list[RunRecord], list[str]]:
    """The folder's config, its runs that have a ``state.json`` (in config order), and one line
    per run whose ``state.json`` cannot be read (the run, the file and why)."""
    cfg, keys = load_config(results)
    records, unreadable = [], []
    for env_id, model, r in keys:
        d = run_dir(results, env_id, model, r)
        try:
            state = read_json(d / "state.json")
        except FileNotFoundError:
            continue  # not started: the tables say how many runs they hold
        except json.JSONDecodeError as e:
            unreadable.append(f"{env_id} {model} run {r}: {d / 'state.json'} is not valid JSON ({e.msg}: char {e.pos})")
            continue
        records.append(RunRecord(env_id, model, r, d, state))
    env_rank = {e: i for i, e in enumerate(cfg.envs)}
    model_rank = {m: i for i, m in enumerate(cfg.models)}
    records.sort(
        key=lambda x: (env_rank.get(x.env, len(env_rank)), x.env, model_rank.get(x.model, len(model_rank)), x.model, x.run)
    )
    return cfg, records, unreadable


def published_table(cfg: Any, rows2: list[dict[str, Any]]) -> tuple[str, list[dict[str, Any]]]:
    """MinAtar's published curves (:mod:`saac.eval.published`) at each MinAtar env's frames of this
    folder, beside every model's Table 2 Avg; empty when no env is a MinAtar game."""
    from saac.eval.published import CURVES, minatar_game, published_at

    games = {e: g for e in _ordered([r["env"] for r in rows2]) if (g := minatar_game(e))}
    if not games:
        return "", []
    models = _ordered([r["model"] for r in rows2])
    avg = {(r["env"], r["model"]): r for r in rows2}
    lines = ["| env | frames | " + " | ".join(models) + " | " + " | ".join(f"published {c}" for c in CURVES) + " |",
             "|---|---|" + "---|" * (len(models) + len(CURVES))]  # fmt: skip
    rows: list[dict[str, Any]] = []
    for env_id, game in games.items():
        frames = cfg.for_env(env_id).total_frames
        theirs = published_at(game, frames)
        ours = []
        for m in models:
            r = avg.get((env_id, m))
            ours.append(f"{r['avg_mean']:.2f} ({r['runs']})" if r else "—")
            if r:
                rows.append({"env": env_id, "frames": frames, "source": "saac (Table 2 Avg)", "model": m, "value": r["avg_mean"]})
        for c in CURVES:
            rows.append({"env": env_id, "frames": frames, "source": "published", "model": c, "value": theirs[c]})
        pub = ["—" if theirs[c] is None else f"{theirs[c]:.1f}" for c in CURVES]
        lines.append(f"| {env_id} | {frames:,} | " + " | ".join(ours) + " | " + " | ".join(pub) + " |")
    legend = (
        "Each model's Table 2 Avg (the runs in brackets) at the folder's frames, beside MinAtar's published curves at "
        "the same frames (Young & Tian 2019, read off their figure: `saac.eval.published`; — where another curve hides "
        "the one read, or past their 5M frames). Theirs are the returns seen while training (the last 100 episodes; "
        "epsilon-greedy DQN, sampled-action AC(lambda); 30 runs; all 6 actions; Seaquest before MinAtar's oxygen fix), "
        "ours the trained agents' test scores on each game's minimal action set: a reference, not a like-for-like baseline."
    )
    return "\n".join(lines) + "\n\n" + legend + "\n", rows


def table_scheme(cfg: Any, model: str, env_id: str) -> str:
    """The scheme of a model's Table 2 cells on ``env_id``: the env's (``env_table_scheme``, the
    paper's one sample on Freeway) or ``table_scheme`` for stochastic-activation models, MAP for the others."""
    return cfg.table_scheme_of(env_id) if model_spec(model).stochastic_activation else "map"


def _ordered(values: list[str]) -> list[str]:
    return list(dict.fromkeys(values))


def _cell(stat: Any) -> str:
    return f"{stat.mean:.2f} ± {stat.std:.2f}"


def _scheme_phrase(name: str) -> str:
    scheme = parse_scheme(name)
    if scheme.inference == "map":
        return "Stochastic-activation models act on their MAP activation (z = mu)"
    if scheme.inference == "sample":
        return "Stochastic-activation models act on one sampled activation"
    return f"Stochastic-activation models vote over {scheme.n_votes} sampled activations"


def table2(cfg: Any, records: list[RunRecord]) -> tuple[str, list[dict[str, Any]]]:
    envs, models = _ordered([r.env for r in records]), _ordered([r.model for r in records])
    rows, lines = [], []
    header = "| env | " + " | ".join(f"{m} Best | {m} Avg" for m in models) + " |"
    lines += [header, "|" + "---|" * (1 + 2 * len(models))]
    for env_id in envs:
        cells = [env_id]
        for m in models:
            scheme = table_scheme(cfg, m, env_id)
            runs = [r for r in records if r.env == env_id and r.model == m and scheme in r.tests]
            if not runs:
                cells += ["—", "—"]
                continue
            ba: BestAvg = best_and_avg([r.tests[scheme] for r in runs])
            n_req = cfg.runs
            note = "" if len(runs) >= n_req else f" ({len(runs)}/{n_req} runs)"
            cells += [_cell(ba.best), _cell(ba.avg) + note]
            rows.append({
                "env": env_id, "model": m, "scheme": scheme, "runs": len(runs), "best_run": runs[ba.best_run].run,
                "best_mean": ba.best.mean, "best_std": ba.best.std, "avg_mean": ba.avg.mean, "avg_std": ba.avg.std,
                "run_means": ";".join(f"{x:.6g}" for x in ba.run_means),
            })  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    odd = {e: cfg.table_scheme_of(e) for e in envs if cfg.table_scheme_of(e) != cfg.table_scheme}
    exceptions = "".join(f" On {e}: {_scheme_phrase(s)}." for e, s in odd.items())
    legend = (
        f"Best: the best run's test score, mean ± std over {cfg.test_seeds} test seeds; Avg: mean ± std over the runs' means "
        f"(paper section 5.2, steps 4-5). {_scheme_phrase(cfg.table_scheme)}; the others act greedily "
        f"(NoisyNet with its mean weights).{exceptions}"
    )
    return "\n".join(lines) + "\n\n" + legend + "\n", rows


def table3(cfg: Any, records: list[RunRecord]) -> tuple[str, list[dict[str, Any]]]:
    envs = _ordered([r.env for r in records])
    models = [m for m in _ordered([r.model for r in records]) if model_spec(m).stochastic_activation]
    out: list[str] = []
    rows: list[dict[str, Any]] = []
    if not models:
        return "No stochastic-activation model in these results: Table 3 compares none.\n", rows
    for env_id in envs:
        for stat in ("Best", "Avg"):
            out += [f"**{env_id}** — {stat}", "", "| inference | " + " | ".join(models) + " |", "|" + "---|" * (1 + len(models))]
            for name in cfg.schemes:
                scheme = parse_scheme(name)
                cells = [scheme.label]
                for m in models:
                    runs = [r for r in records if r.env == env_id and r.model == m and name in r.tests]
                    if not runs:
                        cells.append("—")
                        continue
                    ba = best_and_avg([r.tests[name] for r in runs])
                    cells.append(_cell(ba.best if stat == "Best" else ba.avg))
                    if stat == "Best":
                        rows.append({
                            "env": env_id, "model": m, "scheme": name, "label": scheme.label, "runs": len(runs),
                            "best_mean": ba.best.mean, "best_std": ba.best.std, "avg_mean": ba.avg.mean, "avg_std": ba.avg.std,
                        })  # fmt: skip
                out.append("| " + " | ".join(cells) + " |")
            out.append("")
    legend = "Rows: MAP (z = mu), 1 sampled activation, majority vote over N sampled activations (paper Table 3)."
    return "\n".join(out) + legend + "\n", rows


def table4(cfg: Any, records: list[RunRecord]) -> tuple[str, list[dict[str, Any]]]:
    """Table 4 (its left half for the DDPG family, its right half for the ACER family): per model, the median over runs of the first iteration whose
    validation mean reached the env's threshold (``env_solve_at``, else ``solve_at``; envs with neither are left out) (an unsolved run counts as never: if half the runs or
    more did not solve, the median is "not solved"), with the runs solved and the median best
    validation score."""
    envs, models = _ordered([r.env for r in records]), _ordered([r.model for r in records])
    thresholds = {e: cfg.for_env(e).solve_at for e in envs}  # env_solve_at, else solve_at
    envs = [e for e in envs if thresholds[e] is not None]
    if not envs:
        return "", []
    per_iteration = cfg.n_envs * cfg.n_steps
    lines = ["| env | model | solved at | median iteration of solving | runs solved | median best validation | iterations run | median env steps to solve |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    rows = []
    for env_id in envs:
        for m in models:
            runs = [r for r in records if r.env == env_id and r.model == m and r.history]
            if not runs:
                continue
            solved_at = [next((h["update"] for h in r.history if row_solves(h, thresholds[env_id])), None) for r in runs]
            keyed = sorted(math.inf if u is None else float(u) for u in solved_at)
            median = float(np.median(keyed)) if keyed else math.inf
            best = float(np.median([max(h["val_mean"] for h in r.history) for r in runs]))
            ran = int(np.median([r.history[-1]["update"] for r in runs]))
            n_solved = sum(u is not None for u in solved_at)
            cell = "not solved" if not math.isfinite(median) else f"{median:g}"
            steps = "not solved" if not math.isfinite(median) else f"{median * per_iteration:,.0f}"
            lines.append(
                f"| {env_id} | {m} | {thresholds[env_id]:g} | {cell} | {n_solved}/{len(runs)} | {best:.1f} | {ran} | {steps} |"
            )
            rows.append({"env": env_id, "model": m, "solve_at": thresholds[env_id], "median_iteration_solved": median if math.isfinite(median) else "",
                         "median_steps_solved": median * per_iteration if math.isfinite(median) else "",
                         "runs_solved": n_solved, "runs": len(runs), "median_best_validation": best, "median_iterations_run": ran,
                         "solved_iterations": ";".join("" if u is None else str(u) for u in solved_at)})  # fmt: skip
    n_solve = cfg.solve_episodes or cfg.val_episodes
    legend = (
        f"Solved: the mean of {n_solve} greedy episode(s) from the validation seed reached the env's threshold (solved at). One iteration is {cfg.n_envs} env(s) x {cfg.n_steps} steps = "
        f"{per_iteration} env steps (for the off-policy models, followed by their gradient steps); validation every "
        f"{cfg.val_every} iterations over {cfg.val_episodes} greedy episode(s) (paper Table 4: DDPG's left half, ACER's right half)."
    )
    return "\n".join(lines) + "\n\n" + legend + "\n", rows


def exploration_table(records: list[RunRecord]) -> tuple[str, list[dict[str, Any]]]:
    """Per env and model, the median over runs of the behaviour-action std (``saac.eval.exploration``)
    measured when training started and when it ended; empty without a model of the DDPG family."""
    envs, models = _ordered([r.env for r in records]), _ordered([r.model for r in records])
    lines = ["| env | model | behaviour-action std at start | at end | runs |", "|---|---|---|---|---|"]
    rows = []
    for env_id in envs:
        for m in models:
            runs = [r for r in records if r.env == env_id and r.model == m and r.state.get("behaviour_action_std")]
            if not runs or not model_spec(m).ddpg_family:
                continue
            cells, row = [], {"env": env_id, "model": m, "runs": len(runs)}
            for when in ("init", "final"):
                values = [r.state["behaviour_action_std"][when] for r in runs if when in r.state["behaviour_action_std"]]
                row[when] = float(np.median(values)) if values else ""
                cells.append(f"{row[when]:.4f}" if values else "—")
            lines.append(f"| {env_id} | {m} | {cells[0]} | {cells[1]} | {len(runs)} |")
            rows.append(row)
    if not rows:
        return "", []
    legend = (
        f"The spread of the behaviour actions (scaled to [-1, 1]) at {BEHAVIOUR_STATES} states of the validation env under "
        f"random actions: sqrt of the mean over states and action dimensions of the variance over {BEHAVIOUR_SAMPLES} independent draws of "
        "the exploration (sampled activations, a perturbed actor, the action noise from its stationary distribution), "
        "median over runs."
    )
    return "\n".join(lines) + "\n\n" + legend + "\n", rows


def disagreement_table(records: list[RunRecord]) -> tuple[str, list[dict[str, Any]]]:
    """Per env and model, the median over runs of ``greedy_disagreement`` (``saac.eval.exploration``:
    the share of a greedy episode's steps at which the behaviour action differs from the greedy
    one) at the first validation after the start, over all validations (their mean), at the last
    one and on the tested checkpoint; empty when no run recorded it (the DQN family's runs do)."""
    envs, models = _ordered([r.env for r in records]), _ordered([r.model for r in records])
    lines = ["| env | model | first validation | mean over validations | last validation | tested checkpoint | runs |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    rows = []
    for env_id in envs:
        for m in models:
            runs = [r for r in records if r.env == env_id and r.model == m and "greedy_disagreement" in r.state]
            if not runs:
                continue
            series = [[h["greedy_disagreement"] for h in r.history if "greedy_disagreement" in h] for r in runs]
            row = {
                "env": env_id,
                "model": m,
                "first": float(np.median([s[1] if len(s) > 1 else s[0] for s in series])),
                "mean": float(np.median([np.mean(s) for s in series])),
                "last": float(np.median([s[-1] for s in series])),
                "tested": float(np.median([r.state["greedy_disagreement"] for r in runs])),
                "runs": len(runs),
            }
            cells = " | ".join(f"{row[k]:.3f}" for k in ("first", "mean", "last", "tested"))
            lines.append(f"| {env_id} | {m} | {cells} | {len(runs)} |")
            rows.append(row)
    if not rows:
        return "", []
    legend = (
        "The share of the steps of one greedy episode (the validation seed; the first test seed for the tested "
        "checkpoint) at which the behaviour action, drawn as training draws it (epsilon-greedy where it is on, then the "
        "network's noise), differs from the greedy action; median over runs. The first validation is the one after "
        "update 0. Epsilon-greedy alone gives about epsilon (1 - 1 / actions), a greedy Q-network 0."
    )
    return "\n".join(lines) + "\n\n" + legend + "\n", rows


def _csv(rows: list[dict[str, Any]]) -> str:
    if not rows:
        return ""
    buf = io.StringIO()
    w = csv.DictWriter(buf, list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _best_run(cfg: Any, records: list[RunRecord], env_id: str, model: str) -> RunRecord | None:
    """The run whose test score is best (the one Table 2's Best shows); the first run when
    none is tested yet."""
    runs = [r for r in records if r.env == env_id and r.model == model]
    if not runs:
        return None
    scheme = table_scheme(cfg, model, env_id)
    tested = [r for r in runs if scheme in r.tests]
    if tested:
        return max(tested, key=lambda r: float(np.mean(r.tests[scheme])))
    return min(runs, key=lambda r: r.run)


def display_frame(obs: np.ndarray) -> np.ndarray:
    """One observation as an image for Fig. 3: channel-first RGB / gray as it is; MinAtar's boolean
    channels (one object kind each) as one map of which channel is on; other stacks by their last channel."""
    if obs.ndim != 3:
        return obs
    if obs.shape[0] in (1, 3):
        return np.moveaxis(obs, 0, -1)
    if obs.shape[-1] in (1, 3):
        return obs
    if np.isin(obs, (0.0, 1.0)).all():
        return (np.arange(1, obs.shape[0] + 1).reshape(-1, 1, 1) * obs).max(0)
    return obs[-1]


def plot_training_curves(cfg: Any, records: list[RunRecord], env_id: str, path: Path) -> bool:
    """Fig. 2: validation score over training frames, median over runs and interquartile range."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    drawn = False
    for m in _ordered([r.model for r in records if r.env == env_id]):
        runs = [r for r in records if r.env == env_id and r.model == m and r.history]
        if not runs:
            continue
        curves = [[h["val_mean"] for h in r.history] for r in runs]
        med, q25, q75 = median_iqr(curves)
        frames = np.asarray([h["frames"] for h in min((r.history for r in runs), key=len)][: len(med)])
        (line,) = ax.plot(frames, med, label=f"{m} ({len(runs)} runs)")
        ax.fill_between(frames, q25, q75, color=line.get_color(), alpha=0.2)
        drawn = True
    if drawn:
        ax.set(xlabel="training frames", ylabel="validation score", title=f"{env_id}: median and IQR over runs")
        ax.legend()
        fig.tight_layout()
        _save(fig, path)
    plt.close(fig)
    return drawn


def _probes(run: RunRecord) -> list[tuple[int, np.ndarray]]:
    out = []
    for p in sorted((run.dir / "probes").glob("variance_*.npz")):
        with np.load(p) as z:
            out.append((int(z["update"]), np.asarray(z["variance"])))
    return out


def plot_value_variance(run: RunRecord, path: Path, last_only: bool = False) -> bool:
    """Fig. 4 (every probed checkpoint) or Fig. 5 (the last one): the sample variance of V over
    5 activation samples at each step of a validation episode."""
    import matplotlib.pyplot as plt

    probes = _probes(run)
    if not probes:
        return False
    if last_only:
        probes = probes[-1:]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for update, var in probes:
        ax.plot(np.arange(1, len(var) + 1), var, label=f"update {update}", lw=1.0, marker="o" if len(var) <= 50 else None, ms=3)
    ax.set(xlabel="step t", ylabel="value variance σ_v²", title=f"{run.model} on {run.env} (run {run.run})")
    if len(probes) > 1:
        ax.legend()
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)
    return True


def plot_action_votes(run: RunRecord, path: Path, n_actions: int | None = None) -> bool:
    """Fig. 3: at chosen states of a test episode, how many of the sampled policies pick each action."""
    import matplotlib.pyplot as plt

    p = run.dir / "probes" / "votes.npz"
    if not p.exists():
        return False
    with np.load(p) as z:
        states, obs, votes = z["states"], z["obs"], z["votes"]
        n_actions = n_actions or (int(z["n_actions"]) if "n_actions" in z else None)
    if votes.size == 0:
        return False  # continuous actions: nothing to count
    k = votes.shape[1]
    n_actions = n_actions or int(votes.max()) + 1
    image = obs.ndim == 4
    fig, axes = plt.subplots(2 if image else 1, len(states), figsize=(2.6 * len(states), 4.6 if image else 2.6), squeeze=False)
    for j, s in enumerate(states):
        counts = np.bincount(votes[s], minlength=n_actions)
        ax = axes[-1][j]
        ax.bar(np.arange(n_actions), counts)
        ax.set(ylim=(0, k), xticks=np.arange(n_actions), title=f"step {s}", xlabel="action")
        if j == 0:
            ax.set_ylabel(f"votes (of {k})")
        if image:
            frame = display_frame(obs[j])
            lo, hi = float(frame.min()), float(frame.max())
            axes[0][j].imshow(((frame - lo) / (hi - lo + 1e-8)).squeeze(), cmap="gray")
            axes[0][j].axis("off")
        else:
            ax.set_title(f"step {s}\nobs {np.round(obs[j], 2).tolist()}", fontsize=7)
    fig.suptitle(f"{run.model} on {run.env}: actions of {k} sampled policies")
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)
    return True


def _save(fig: Any, path: Path) -> None:
    write_atomic(path, png_bytes(fig))


def report(
    results: str | Path,
    out: str | Path | None = None,
    plots: bool = True,
    *,
    baseline: str | None = None,
    score_bounds: dict[str, list[float]] | None = None,
    reps: int = BOOTSTRAP_REPS,
    seed: int = 0,
    skip_unreadable: bool = False,
    models: Sequence[str] | None = None,
    envs: Sequence[str] | None = None,
) -> Report:
    """Writes ``table2.{md,csv}``, ``table3.{md,csv}``, the rliable aggregate (``aggregate.md`` and
    its CSVs and PNGs, see ``saac.eval.aggregate``), the figures and ``report.md`` (all of it on
    one page, the figures inline: :func:`report_page`) into ``out`` (default
    ``<results>/report``) and returns the tables. ``baseline`` is the model the probability of
    improvement compares with (default A3C-LSTM when present, else the first model);
    ``score_bounds`` (env id -> [low, high]) normalises the scores, by default min-max between a
    random policy's score (measured once, cached in ``<results>/random_scores.json``) and the best
    run; ``reps`` bootstrap resamples drawn after ``np.random.seed(seed)``.

    A run whose ``state.json`` cannot be read raises :class:`UnreadableRuns` naming every such
    run, unless ``skip_unreadable``: then the tables leave them out and every Markdown file names
    them. Every Markdown file ends with the code that trained the runs and the code of this
    report; an ``OtherCodeWarning`` says when they may differ, an ``OtherMachineWarning`` when the
    runs ran on different kinds of CPU (:func:`machines_note`). ``models`` reports only those of the
    folder's models, in that order (say, a study's first comparison beside the runs added later);
    ``envs`` only the runs on those of the folder's envs (say, every game but one: whether a result
    holds without it), each env's scores normalised as in the whole folder's report."""
    import matplotlib

    matplotlib.use("Agg")
    results = Path(results)
    cfg, records, unreadable = collect(results)
    if models is not None:  # a comparison among some of the folder's models, in the order given
        found = sorted({r.model for r in records})
        wanted = validation.names("models (of the folder's runs)", list(models), found)
        rank = {m: i for i, m in enumerate(wanted)}
        env_rank = {e: i for i, e in enumerate(cfg.envs)}
        records = sorted(
            (r for r in records if r.model in rank),
            key=lambda r: (env_rank.get(r.env, len(env_rank)), r.env, rank[r.model], r.run),
        )
    if envs is not None:  # the runs on some of the folder's envs, in the folder's order
        wanted_envs = set(validation.names("envs (of the folder's runs)", list(envs), _ordered([r.env for r in records])))
        records = [r for r in records if r.env in wanted_envs]
        unreadable = [u for u in unreadable if u.split(" ", 1)[0] in wanted_envs]
    _check_readable(results, records, unreadable, skip_unreadable)
    _warn_other_machines(results, records)
    out = Path(out) if out is not None else results / "report"
    tables, outputs = _tables(cfg, records)
    agg = _aggregate(cfg, records, results, baseline=baseline, score_bounds=score_bounds, reps=reps, seed=seed, plots=plots)
    code_note, footer = _code_footer(results, unreadable)
    files = []
    for name, text in [*outputs, *agg.outputs.items()]:
        write_atomic(out / name, text + footer if isinstance(text, str) and name.endswith(".md") else text)
        files.append(out / name)
    if plots:
        files += _figures(cfg, records, out)
    markdown = [(n, t) for n, t in [*outputs, *agg.outputs.items()] if n.endswith(".md") and isinstance(t, str)]
    page = report_page(cfg, records, markdown, files, footer)
    write_atomic(out / REPORT_PAGE, page)
    files.append(out / REPORT_PAGE)
    return Report(
        tables["table2"], tables["table3"], files, tables["table4"], agg.markdown, tables["exploration"], code_note, unreadable
    )


def _check_readable(results: Path, records: list[RunRecord], unreadable: list[str], skip_unreadable: bool) -> None:
    """Refuses a report that would lack runs (unless ``skip_unreadable``) or have none."""
    if unreadable and not skip_unreadable:
        raise UnreadableRuns(
            f"{len(unreadable)} run(s) of {str(results)!r} cannot be read, so the tables would lack them:\n  "
            + "\n  ".join(unreadable)
            + "\ndelete those runs' folders and call run again to train them anew, or report without them "
            "(--skip-unreadable; skip_unreadable=True)"
        )
    if not records:
        raise ValueError(f"results folder {str(results)!r} holds no run yet; start one with `python -m saac.bench run`")


def _tables(cfg: Any, records: list[RunRecord]) -> tuple[dict[str, str], list[tuple[str, str]]]:
    """The tables' Markdown by name (``table2``, ``table3``, ``table4``, ``exploration``) and the
    files that hold them, ``(name, text)``, each table's Markdown then its CSV; Table 4, MinAtar's
    published curves, the behaviour-action std and the disagreement only where they apply."""
    t2, rows2 = table2(cfg, records)
    t3, rows3 = table3(cfg, records)
    t4, rows4 = table4(cfg, records)
    outputs = [
        ("table2.md", "# Table 2\n\n" + t2),
        ("table2.csv", _csv(rows2)),
        ("table3.md", "# Table 3\n\n" + t3),
        ("table3.csv", _csv(rows3)),
    ]
    if t4:
        outputs += [("table4.md", "# Table 4\n\n" + t4), ("table4.csv", _csv(rows4))]
    tp, rowsp = published_table(cfg, rows2)
    if tp:
        outputs += [("published.md", "# MinAtar's published curves at these frames\n\n" + tp), ("published.csv", _csv(rowsp))]
    tx, rowsx = exploration_table(records)
    if tx:
        outputs += [("exploration.md", "# Behaviour-action std\n\n" + tx), ("exploration.csv", _csv(rowsx))]
    td, rowsd = disagreement_table(records)
    if td:
        outputs += [("disagreement.md", "# Behaviour against greedy actions\n\n" + td), ("disagreement.csv", _csv(rowsd))]
    return {"table2": t2, "table3": t3, "table4": t4, "exploration": tx}, outputs


def _aggregate(cfg: Any, records: list[RunRecord], results: Path, *, plots: bool, **options: Any) -> Any:
    """The rliable aggregate of the runs (``saac.eval.aggregate.aggregate_report`` with ``options``:
    baseline, score_bounds, reps, seed), each under its model's Table 2 scheme; the random policy's
    scores cached in the results folder, rewritten when some were played."""
    cache = results / RANDOM_SCORES
    schemes = {(r.env, r.model): table_scheme(cfg, r.model, r.env) for r in records}
    agg = aggregate_report(cfg, records, schemes, make_env, **options, random_cache=read_json(cache) if cache.exists() else None,
                           plots=plots)  # fmt: skip
    if agg.random_cache is not None:
        write_json(cache, agg.random_cache)
    return agg


def _code_footer(results: Path, unreadable: list[str]) -> tuple[str, str]:
    """The code line (which code trained the runs, which made this report; an ``OtherCodeWarning``
    to ``report``'s caller where they may differ) and the footer of every Markdown file: the code
    line and the runs left out."""
    code, codes = code_identity(), recorded_codes(read_config(results))
    code_note = code_line(codes, code)
    if not (codes and any(same_code(code, c) for c in codes)):
        warnings.warn(f"{str(results)!r}: {code_note}", OtherCodeWarning, stacklevel=3)
    left_out = "".join(f"\n- {u}" for u in unreadable)
    footer = f"\n{code_note}\n" + (f"\nLeft out, their state.json could not be read:{left_out}\n" if unreadable else "")
    return code_note, footer


def machines_note(records: list[RunRecord]) -> str | None:
    """Which kinds of CPU the runs ran on (``state["machines"]``, ``saac.bench.provenance``), with
    how many runs each, where there are several; None where they are one kind, or unknown (runs
    written before the machines were recorded count as unknown, never as another kind)."""
    counts: dict[str, int] = {}
    for r in records:
        for kind in cpu_kinds(r.state.get("machines", [])):
            counts[kind] = counts.get(kind, 0) + 1
    if len(counts) < 2:
        return None
    unknown = sum(not cpu_kinds(r.state.get("machines", [])) for r in records)
    kinds = "; ".join(f"{n} run(s) on {kind}" for kind, n in counts.items())
    return (f"the runs ran on {len(counts)} kinds of CPU ({kinds}{f'; {unknown} run(s) not recorded' if unknown else ''}): "
            "a run re-run on the same kind of CPU gives the same numbers bit for bit, on another kind only statistically")  # fmt: skip


def _warn_other_machines(results: Path, records: list[RunRecord]) -> None:
    """An ``OtherMachineWarning`` (to stderr; the report's files do not change) where the runs ran
    on several kinds of CPU (:func:`machines_note`)."""
    note = machines_note(records)
    if note is not None:
        warnings.warn(f"{str(results)!r}: {note}", OtherMachineWarning, stacklevel=3)


def _figures(cfg: Any, records: list[RunRecord], out: Path) -> list[Path]:
    """Fig. 2 per env and, for the models with probes, Fig. 3-5 of each env's best run; the files
    written (a figure without data is not)."""
    files = []
    for env_id in _ordered([r.env for r in records]):
        slug = env_slug(env_id)
        if plot_training_curves(cfg, records, env_id, out / f"fig2_training_{slug}.png"):
            files.append(out / f"fig2_training_{slug}.png")
        for m in _ordered([r.model for r in records if r.env == env_id]):
            if not model_spec(m).probes:
                continue
            best = _best_run(cfg, records, env_id, m)
            if best is None:
                continue
            for fig_name, fn in (
                (f"fig3_votes_{slug}_{m}.png", lambda p, b=best: plot_action_votes(b, p)),
                (f"fig4_value_variance_{slug}_{m}.png", lambda p, b=best: plot_value_variance(b, p)),
                (f"fig5_value_variance_last_{slug}_{m}.png", lambda p, b=best: plot_value_variance(b, p, last_only=True)),
            ):
                if fn(out / fig_name):
                    files.append(out / fig_name)
    return files


REPORT_PAGE = "report.md"
"""The one page of a report: every table, the aggregate and every figure, inline."""

_FIGURE_CAPTIONS = {
    "fig2_training_": "Validation score along training (Fig. 2: median and interquartile range over runs)",
    "fig3_votes_": "Action votes over sampled activations (Fig. 3), the best run",
    "fig4_value_variance_": "Value variance across sampled activations at the checkpoints (Fig. 4), the best run",
    "fig5_value_variance_last_": "Value variance at the last checkpoint (Fig. 5), the best run",
}


def report_page(cfg: Any, records: list[RunRecord], markdown: list[tuple[str, str]], files: list[Path], footer: str) -> str:
    """``report.md``: each Markdown file of the report (``(name, text)`` in ``markdown``) as a
    section, the aggregate's figures after its section, then every other PNG in ``files``,
    embedded with relative links (a docs site or a Git host shows them in place)."""
    envs, models = _ordered([r.env for r in records]), _ordered([r.model for r in records])
    runs = len({(r.env, r.model, r.run) for r in records})
    lines = [
        f"# Report: {', '.join(models)} on {', '.join(envs)}",
        "",
        f"{runs} run(s) read; frames per run: "
        + ", ".join(f"{e} {cfg.for_env(e).total_frames:,}" for e in envs)
        + ". The tables are also in the CSV files beside this page.",
    ]
    pngs = [f.name for f in files if f.suffix == ".png"]
    aggregate_figures = [n for n in pngs if n in ("aggregate_iqm.png", "performance_profile.png")]
    for name, text in markdown:
        heading, _, body = text.partition("\n")
        lines += ["", "#" + heading if heading.startswith("# ") else f"## {name}", "", body.strip()]
        if name == "aggregate.md":
            lines += ["", *(f"![{n[:-4].replace('_', ' ')}]({n})" for n in aggregate_figures)]
    per_run = [n for n in pngs if n not in aggregate_figures]
    if per_run:
        lines += ["", "## Figures"]
    for n in per_run:
        prefix = max((p for p in _FIGURE_CAPTIONS if n.startswith(p)), key=len, default="")
        caption = _FIGURE_CAPTIONS.get(prefix, n[:-4])
        lines += ["", f"{caption}: `{n[len(prefix) : -4]}`" if prefix else caption, "", f"![{caption}]({n})"]
    return "\n".join(lines) + "\n" + footer


def code_line(trained: list[dict[str, Any]], now: dict[str, Any]) -> str:
    """``Code: trained by ...; this report by ...`` (the same code named once)."""
    by = "; then ".join(describe(c) for c in trained) if trained else describe(None)
    if trained and all(same_code(now, c) for c in trained):
        return f"Code: trained and reported by {by}."
    return f"Code: trained by {by}; this report by {describe(now)}."


__all__ = [
    "REPORT_PAGE",
    "Report",
    "UnreadableRuns",
    "code_line",
    "collect",
    "exploration_table",
    "machines_note",
    "report",
    "report_page",
    "table2",
    "table3",
    "table4",
]
