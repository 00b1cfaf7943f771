"""Statistics across runs and envs that the field expects beside the paper's Best / Avg
(Agarwal et al., 2021, "Deep RL at the edge of the statistical precipice", with ``rliable``):
the interquartile mean (IQM) of normalised scores with 95% stratified bootstrap CIs, the
probability of improvement over a baseline model, and performance profiles.

The inputs are one score per (run, env): a run's test score under its model's Table 2 scheme,
averaged over the test seeds. Every model enters with the same number of runs, the lowest run
ids with a test score on every env (a fair IQM and profile need the same sample size); the runs
left out are named in the report. Scores are normalised per env by ``(x - low) / (high - low)``:
given bounds (e.g. random and human scores), or min-max between a uniform-random policy's test
score and the best run score of any model in the folder.

``rliable`` resamples with numpy's global generator and ignores ``random_state``: each bootstrap
here runs inside ``seeded_global_rng(seed)``, which seeds ``np.random`` and restores its state
afterwards, so a report is reproducible byte for byte and the caller's stream is untouched.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from saac import validation
from saac.eval.seeds import SeedPlan

RANDOM_SCORES = "random_scores.json"
"""The file (in the results folder) that caches the random policy's test scores per env."""
DEFAULT_BASELINE = "A3C-LSTM"
"""The baseline of the probability of improvement when present (the paper's deterministic A3C-LSTM)."""
BOOTSTRAP_REPS = 2000
"""Bootstrap resamples of the 95% CIs unless told otherwise (``--reps``)."""
PNG_DPI = 110
"""Resolution of every figure of a report or a sweep."""
RANDOM_POLICY = "uniform-random policy (action_space.sample, the action space seeded with each test seed)"


@contextmanager
def seeded_global_rng(seed: int) -> Iterator[None]:
    """Seeds numpy's global generator (the one rliable draws from) and restores its state on exit."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


@dataclass(frozen=True)
class ScoreMatrix:
    """Raw scores, ``scores[model]`` of shape (runs x envs), rows in the order of ``runs[model]``."""

    envs: tuple[str, ...]
    scores: dict[str, np.ndarray]
    runs: dict[str, tuple[int, ...]]
    """the run ids used per model (the same count for every model)."""
    dropped: dict[str, tuple[int, ...]]
    """complete runs left out so every model has the same number; models absent have none left out."""
    incomplete: tuple[str, ...]
    """models with no run tested on every env (not aggregated)."""
    best: dict[str, tuple[float, str, int]]
    """per env, the best run score of any model in the folder: (score, model, run)."""


def score_matrix(records: Sequence[Any], schemes: Mapping[tuple[str, str], str]) -> ScoreMatrix:
    """From a folder's runs (``env``, ``model``, ``run``, ``tests``), one score per (run, env): the
    mean over test seeds of ``tests[schemes[env, model]]``."""
    per_run: dict[tuple[str, str, int], float] = {}
    for r in records:
        scheme = schemes[r.env, r.model]
        if r.tests.get(scheme):
            per_run[r.env, r.model, r.run] = float(np.mean(r.tests[scheme]))
    envs = tuple(dict.fromkeys(e for e, _, _ in per_run))
    models = list(dict.fromkeys(r.model for r in records))
    complete = {m: sorted({r for (_, mm, r) in per_run if mm == m and all((e, m, r) in per_run for e in envs)}) for m in models}
    used = [m for m in models if complete.get(m)]
    n = min((len(complete[m]) for m in used), default=0)
    runs = {m: tuple(complete[m][:n]) for m in used}
    dropped = {m: tuple(complete[m][n:]) for m in used if len(complete[m]) > n}
    scores = {m: np.array([[per_run[e, m, r] for e in envs] for r in runs[m]], dtype=np.float64) for m in used}
    best = {}
    for e in envs:
        (score, m, r) = max((s, m, r) for (ee, m, r), s in per_run.items() if ee == e)
        best[e] = (score, m, r)
    return ScoreMatrix(envs, scores, runs, dropped, tuple(m for m in models if m not in runs), best)


@dataclass(frozen=True)
class Bounds:
    """Normalisation of one env: ``(x - low) / span``, ``span = high - low`` (1 when high <= low)."""

    low: float
    high: float
    source: str

    @property
    def span(self) -> float:
        return self.high - self.low if self.high > self.low else 1.0


def given_bounds(score_bounds: Mapping[str, Sequence[float]], envs: Sequence[str]) -> dict[str, Bounds]:
    """``score_bounds`` (env id -> [low, high]) checked for every env; other keys are ignored."""
    if not isinstance(score_bounds, Mapping):
        raise ValueError(f"score_bounds must map env ids to [low, high], got {score_bounds!r}")
    missing = [e for e in envs if e not in score_bounds]
    if missing:
        raise ValueError(
            f"score_bounds has no [low, high] for env(s) {missing}; give one pair for every env of the folder: {list(envs)}"
        )
    out = {}
    for e in envs:
        pair = score_bounds[e]
        if not isinstance(pair, Sequence) or isinstance(pair, str) or len(pair) != 2:
            raise ValueError(f"score_bounds[{e!r}] must be [low, high], got {pair!r}")
        low = validation.number(f"score_bounds[{e!r}] low", pair[0])
        high = validation.number(f"score_bounds[{e!r}] high", pair[1])
        if high <= low:
            raise ValueError(f"score_bounds[{e!r}] must have high > low, got {list(pair)!r}")
        out[e] = Bounds(low, high, "given")
    return out


def min_max_bounds(matrix: ScoreMatrix, random_scores: Mapping[str, float]) -> dict[str, Bounds]:
    """Low: the random policy's score; high: the best run score of any model in the folder."""
    out = {}
    for e in matrix.envs:
        best, model, run = matrix.best[e]
        note = "" if best > random_scores[e] else "; no run beat the random policy: span set to 1"
        out[e] = Bounds(random_scores[e], best, f"random policy / best run ({model} run {run}){note}")
    return out


def normalise(matrix: ScoreMatrix, bounds: Mapping[str, Bounds]) -> dict[str, np.ndarray]:
    low = np.array([bounds[e].low for e in matrix.envs])
    span = np.array([bounds[e].span for e in matrix.envs])
    return {m: (x - low) / span for m, x in matrix.scores.items()}


def choose_baseline(models: Sequence[str], baseline: str | None) -> str:
    """``baseline`` when given (it must be one of ``models``), else A3C-LSTM when present, else the first model."""
    if baseline is None:
        return DEFAULT_BASELINE if DEFAULT_BASELINE in models else models[0]
    if baseline not in models:
        raise ValueError(
            f"baseline {baseline!r} is not a model with runs tested on every env in this folder; choose one of {list(models)}"
        )
    return baseline


@dataclass(frozen=True)
class Interval:
    """A point estimate and its 95% bootstrap CI."""

    point: float
    low: float
    high: float

    def __str__(self) -> str:
        return f"{self.point:.3f} [{self.low:.3f}, {self.high:.3f}]"


@dataclass(frozen=True)
class Aggregate:
    """The rliable estimates from normalised (runs x envs) scores per model."""

    iqm: dict[str, Interval]
    baseline: str
    improvement: dict[str, Interval]
    """P(model > baseline) for every model but the baseline."""
    taus: np.ndarray
    profiles: dict[str, np.ndarray]
    """fraction of (run, env) normalised scores above each tau."""
    profile_cis: dict[str, np.ndarray]
    """(2, len(taus)): lower and upper 95% bounds."""
    reps: int
    seed: int


def iqm_func(x: np.ndarray) -> np.ndarray:
    """``rliable.metrics.aggregate_iqm`` as the 1-D array ``get_interval_estimates`` wants."""
    from rliable import metrics

    return np.array([metrics.aggregate_iqm(x)])


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """``rliable.metrics.probability_of_improvement`` in numpy: per env P(X > Y) + P(X = Y) / 2
    over all pairs of runs (the Mann-Whitney U / (n_x n_y)), averaged over envs. rliable calls
    scipy's test per env, about 3 ms a bootstrap resample; this is the same number, vectorised."""
    a, b = np.asarray(x)[:, None, :], np.asarray(y)[None, :, :]
    return float(np.mean((a > b).mean(axis=(0, 1)) + 0.5 * (a == b).mean(axis=(0, 1))))


def improvement_func(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.array([probability_of_improvement(x, y)])


def score_distribution(scores: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """rliable's default profile (the fraction of all run x env scores above each tau), vectorised over tau."""
    return (np.asarray(scores).reshape(-1, 1) > np.asarray(taus).reshape(1, -1)).mean(axis=0)


def aggregate(
    normalised: Mapping[str, np.ndarray], baseline: str, reps: int = BOOTSTRAP_REPS, seed: int = 0, n_taus: int = 51
) -> Aggregate:
    """IQM (per model), probability of improvement over ``baseline`` and performance profiles
    (``n_taus`` thresholds over [0, 1]); each of the three bootstraps starts from ``np.random.seed(seed)``."""
    from rliable import library

    validation.integer("reps", reps, low=1)
    validation.integer("seed", seed, low=0)
    validation.integer("n_taus", n_taus, low=2)
    scores = dict(normalised)
    if baseline not in scores:
        raise ValueError(f"baseline {baseline!r} is not one of the aggregated models {list(scores)}")
    with seeded_global_rng(seed):
        points, cis = library.get_interval_estimates(scores, iqm_func, reps=reps)
    iqm = {m: Interval(float(points[m][0]), float(cis[m][0, 0]), float(cis[m][1, 0])) for m in scores}
    pairs = {m: [scores[m], scores[baseline]] for m in scores if m != baseline}
    improvement = {}
    if pairs:
        with seeded_global_rng(seed):
            points, cis = library.get_interval_estimates(pairs, improvement_func, reps=reps)
        improvement = {m: Interval(float(points[m][0]), float(cis[m][0, 0]), float(cis[m][1, 0])) for m in pairs}
    taus = np.linspace(0.0, 1.0, n_taus)
    with seeded_global_rng(seed):
        profiles, profile_cis = library.create_performance_profile(
            scores, taus, custom_profile_func=score_distribution, reps=reps
        )
    return Aggregate(iqm, baseline, improvement, taus, dict(profiles), dict(profile_cis), reps, seed)


def random_policy_scores(env: gym.Env, seeds: Sequence[int], episodes: int, max_steps: int | None = None) -> list[float]:
    """Per seed, the mean return of ``episodes`` episodes of a uniform-random policy, played as
    the tests are (the first reset takes the seed, the next ones continue its stream; the action
    space is seeded with it too); ``max_steps`` cuts an episode (its return so far counts)."""
    validation.integer("episodes", episodes, low=1)
    out = []
    for seed in seeds:
        env.action_space.seed(seed)
        returns = []
        for ep in range(episodes):
            env.reset(seed=seed if ep == 0 else None)
            total, steps = 0.0, 0
            while True:
                _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
                total += float(reward)
                steps += 1
                if terminated or truncated or (max_steps is not None and steps >= max_steps):
                    break
            returns.append(total)
        out.append(float(np.mean(returns)))
    return out


def random_scores(
    cfg: Any, envs: Sequence[str], make_env: Callable[[str, dict[str, Any]], gym.Env], cached: Mapping[str, Any] | None = None
) -> tuple[dict[str, float], dict[str, Any]]:
    """The random policy's test score per env (mean over the protocol's test seeds), reusing a
    cached entry made with the same env kwargs, seeds, episodes and step cap. Returns the scores
    and the cache's new content (the old one when nothing was played)."""
    seeds = SeedPlan(cfg.seed, cfg.n_envs, cfg.test_seeds).test
    key = {
        "policy": RANDOM_POLICY,
        "env_kwargs": cfg.env_kwargs,
        "seeds": seeds,
        "episodes": cfg.test_episodes,
        "max_steps": cfg.max_eval_steps,
    }
    cache = dict(cached or {})
    for e in envs:
        entry = cache.get(e)
        if isinstance(entry, dict) and all(entry.get(k) == v for k, v in key.items()):
            continue
        env = make_env(e, cfg.env_kwargs)
        try:
            per_seed = random_policy_scores(env, seeds, cfg.test_episodes, cfg.max_eval_steps)
        finally:
            env.close()
        cache[e] = {**key, "per_seed": per_seed, "score": float(np.mean(per_seed))}
    return {e: float(cache[e]["score"]) for e in envs}, cache


def plot_iqm(agg: Aggregate, n_runs: int, n_envs: int) -> bytes:
    """IQM of normalised scores per model with its 95% CI as a bar."""
    import matplotlib.pyplot as plt

    models = list(agg.iqm)
    fig, ax = plt.subplots(figsize=(6.4, 0.6 + 0.5 * len(models)))
    for i, m in enumerate(models):
        est = agg.iqm[m]
        ax.barh(i, est.high - est.low, left=est.low, height=0.6, alpha=0.4)
        ax.plot([est.point, est.point], [i - 0.3, i + 0.3], color="black", lw=2)
    ax.set_yticks(range(len(models)), models)
    ax.invert_yaxis()
    ax.set(xlabel="IQM of normalised score", title=f"IQM and 95% CI ({n_runs} runs x {n_envs} envs, {agg.reps} resamples)")
    fig.tight_layout()
    return png_bytes(fig)


def plot_profiles(agg: Aggregate) -> bytes:
    """Performance profiles: the fraction of (run, env) scores above tau, with 95% CIs."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for m, profile in agg.profiles.items():
        (line,) = ax.plot(agg.taus, profile, label=m)
        ax.fill_between(agg.taus, agg.profile_cis[m][0], agg.profile_cis[m][1], color=line.get_color(), alpha=0.2)
    ax.set(
        xlabel="normalised score τ", ylabel="fraction of runs with score > τ", ylim=(-0.02, 1.02), title="Performance profiles"
    )
    ax.legend()
    fig.tight_layout()
    return png_bytes(fig)


def png_bytes(fig: Any) -> bytes:
    """A matplotlib figure as PNG bytes at ``PNG_DPI``; the figure is closed."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=PNG_DPI)
    plt.close(fig)
    return buf.getvalue()


def _csv(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _num(x: float) -> str:
    return f"{x:.12g}" if math.isfinite(x) else ""


def counted_runs(ids: Sequence[int]) -> str:
    """How many runs and which: ``"2 (runs 0, 1)"``, ``"1 (run 0)"``, ``"0"`` (a lone id would
    read as a count)."""
    if not ids:
        return "0"
    return f"{len(ids)} ({'run' if len(ids) == 1 else 'runs'} {', '.join(str(r) for r in ids)})"


_runs = counted_runs


@dataclass
class AggregateReport:
    """``markdown``, the files to write into the report folder (name -> text or PNG bytes) and the
    random policy's cache content to write (None when not used or unchanged)."""

    markdown: str
    outputs: dict[str, str | bytes] = field(default_factory=dict)
    random_cache: dict[str, Any] | None = None


def _schemes_of(schemes: Mapping[tuple[str, str], str], model: str, envs: Sequence[str]) -> str:
    """``vote5``, or ``saac/Freeway-v0: sample; saac/Pong-v0: vote5`` where the envs' schemes differ."""
    used = [schemes[e, model] for e in envs]
    if len(set(used)) == 1:
        return used[0]
    return "; ".join(f"{e}: {s}" for e, s in zip(envs, used, strict=True))


def aggregate_report(
    cfg: Any,
    records: Sequence[Any],
    schemes: Mapping[tuple[str, str], str],
    make_env: Callable[[str, dict[str, Any]], gym.Env],
    *,
    baseline: str | None = None,
    score_bounds: Mapping[str, Sequence[float]] | None = None,
    reps: int = BOOTSTRAP_REPS,
    seed: int = 0,
    random_cache: Mapping[str, Any] | None = None,
    plots: bool = True,
) -> AggregateReport:
    """The aggregate section of ``saac.bench report``: ``aggregate.md``, ``aggregate.csv`` (per
    model), ``aggregate_scores.csv`` (every raw and normalised score), ``performance_profile.csv``
    and, with ``plots``, ``aggregate_iqm.png`` and ``performance_profile.png``."""
    matrix = score_matrix(records, schemes)
    models = list(matrix.scores)
    if not models:
        if baseline is not None:
            raise ValueError(
                f"baseline {baseline!r} is not a model with runs tested on every env in this folder; none has any yet"
            )
        return AggregateReport("No run has a test score on every env yet: nothing to aggregate.\n")
    base = choose_baseline(models, baseline)
    bounds, how, new_cache = _bounds(cfg, matrix, make_env, score_bounds, random_cache)
    norm = normalise(matrix, bounds)
    agg = aggregate(norm, base, reps=reps, seed=seed)
    markdown = _aggregate_markdown(cfg, matrix, agg, base, bounds, how, schemes, plots)
    outputs: dict[str, str | bytes] = {
        "aggregate.md": "# Aggregate over runs and envs (rliable)\n\n" + markdown,
        **_aggregate_csvs(matrix, norm, agg, base, bounds),
    }
    if plots:
        outputs["aggregate_iqm.png"] = plot_iqm(agg, len(next(iter(matrix.runs.values()))), len(matrix.envs))
        outputs["performance_profile.png"] = plot_profiles(agg)
    return AggregateReport(markdown, outputs, new_cache)


def _bounds(
    cfg: Any,
    matrix: ScoreMatrix,
    make_env: Callable[[str, dict[str, Any]], gym.Env],
    score_bounds: Mapping[str, Sequence[float]] | None,
    random_cache: Mapping[str, Any] | None,
) -> tuple[dict[str, Bounds], str, dict[str, Any] | None]:
    """Each env's normalisation bounds, how they were chosen (a phrase) and the random policy's cache
    to write (None when unchanged): ``score_bounds`` when given, else min-max between the random
    policy's test score and the best run."""
    if score_bounds is not None:
        return given_bounds(score_bounds, matrix.envs), "given bounds: (score - low) / (high - low)", None
    rand, cache = random_scores(cfg, matrix.envs, make_env, random_cache)
    new_cache = cache if cache != random_cache else None  # rewrite the cache only when something was played
    how = (
        f"min-max, (score - random) / (best - random): random = the test score of a {RANDOM_POLICY} "
        f"over {cfg.test_episodes} episode(s) on each of the {cfg.test_seeds} test seeds"
        + (f", cut at {cfg.max_eval_steps} steps" if cfg.max_eval_steps is not None else "")
        + f" (cached in {RANDOM_SCORES}); best = the best run score of any model in the folder"
    )
    return min_max_bounds(matrix, rand), how, new_cache


def _aggregate_markdown(
    cfg: Any,
    matrix: ScoreMatrix,
    agg: Aggregate,
    base: str,
    bounds: Mapping[str, Bounds],
    how: str,
    schemes: Mapping[tuple[str, str], str],
    plots: bool,
) -> str:
    """``aggregate.md``'s body: the IQM and P(X > base) table, the normalisation and its bounds, which
    scores enter, and what the performance profiles are."""
    models = list(matrix.scores)
    n_runs, n_envs = len(next(iter(matrix.runs.values()))), len(matrix.envs)
    lines = [
        f"IQM of normalised scores over {n_runs} run(s) x {n_envs} env(s) per model, with 95% stratified bootstrap CIs "
        f"({agg.reps} resamples, np.random seeded with {agg.seed}); P(X > {base}): the probability of improvement over {base}.",
        "",
        f"| model | runs used | IQM | 95% CI | P(X > {base}) | 95% CI |",
        "|---|---|---|---|---|---|",
    ]
    for m in models:
        est, imp = agg.iqm[m], agg.improvement.get(m)
        poi = f"{imp.point:.3f} | [{imp.low:.3f}, {imp.high:.3f}]" if imp else "— | —"
        lines.append(f"| {m} | {_runs(matrix.runs[m])} | {est.point:.3f} | [{est.low:.3f}, {est.high:.3f}] | {poi} |")
    lines += ["", f"Normalisation: {how}.", "", "| env | low | high | source |", "|---|---|---|---|"]
    lines += [f"| {e} | {bounds[e].low:.4g} | {bounds[e].high:.4g} | {bounds[e].source} |" for e in matrix.envs]
    scheme_note = ", ".join(f"{m}: {_schemes_of(schemes, m, matrix.envs)}" for m in models)
    lines += [
        "",
        f"Scores: each run's test score under its model's Table 2 scheme ({scheme_note}), the mean over its "
        f"{cfg.test_seeds} test seeds; one score per (run, env). Every model enters with the same number of runs: "
        f"its lowest run ids with a test score on every env.",
    ]
    if matrix.dropped:
        lines.append(
            "Runs left out to equalise the count: " + "; ".join(f"{m}: {_runs(r)}" for m, r in matrix.dropped.items()) + "."
        )
    if matrix.incomplete:
        lines.append(f"Not aggregated (no run tested on every env): {', '.join(matrix.incomplete)}.")
    lines += [
        "",
        f"Performance profiles: the fraction of (run, env) normalised scores above τ, {len(agg.taus)} values of τ over [0, 1] "
        "(performance_profile.csv" + (", performance_profile.png" if plots else "") + ").",
    ]
    return "\n".join(lines) + "\n"


def _aggregate_csvs(
    matrix: ScoreMatrix, norm: Mapping[str, np.ndarray], agg: Aggregate, base: str, bounds: Mapping[str, Bounds]
) -> dict[str, str]:
    """``aggregate.csv`` (per model), ``aggregate_scores.csv`` (every raw and normalised score) and
    ``performance_profile.csv``."""
    models = list(matrix.scores)
    n_runs, n_envs = len(next(iter(matrix.runs.values()))), len(matrix.envs)
    per_model = _csv(
        ["model", "runs", "n_runs", "n_envs", "iqm", "iqm_low", "iqm_high", "baseline", "p_improvement", "p_low", "p_high"],
        [
            [
                m,
                ";".join(map(str, matrix.runs[m])),
                n_runs,
                n_envs,
                _num(agg.iqm[m].point),
                _num(agg.iqm[m].low),
                _num(agg.iqm[m].high),
                base,
            ]
            + (
                [_num(agg.improvement[m].point), _num(agg.improvement[m].low), _num(agg.improvement[m].high)]
                if m in agg.improvement
                else ["", "", ""]
            )
            for m in models
        ],
    )
    scores = _csv(
        ["model", "run", "env", "score", "low", "high", "normalised"],
        [
            [m, r, e, _num(matrix.scores[m][i, j]), _num(bounds[e].low), _num(bounds[e].high), _num(norm[m][i, j])]
            for m in models
            for i, r in enumerate(matrix.runs[m])
            for j, e in enumerate(matrix.envs)
        ],
    )
    profiles = _csv(
        ["model", "tau", "fraction", "low", "high"],
        [
            [m, _num(t), _num(agg.profiles[m][k]), _num(agg.profile_cis[m][0, k]), _num(agg.profile_cis[m][1, k])]
            for m in models
            for k, t in enumerate(agg.taus)
        ],
    )
    return {"aggregate.csv": per_model, "aggregate_scores.csv": scores, "performance_profile.csv": profiles}


__all__ = [
    "Aggregate",
    "AggregateReport",
    "BOOTSTRAP_REPS",
    "Bounds",
    "DEFAULT_BASELINE",
    "Interval",
    "RANDOM_SCORES",
    "ScoreMatrix",
    "aggregate",
    "aggregate_report",
    "choose_baseline",
    "counted_runs",
    "given_bounds",
    "improvement_func",
    "iqm_func",
    "min_max_bounds",
    "normalise",
    "png_bytes",
    "probability_of_improvement",
    "random_policy_scores",
    "random_scores",
    "score_distribution",
    "score_matrix",
    "seeded_global_rng",
]
