"""The rliable aggregate of ``saac.bench report`` on hand-made results folders: the IQM, its CI and
the probability of improvement are rliable's on the normalised (runs x envs) matrix with the same
seed, the bounds are the ones the report states, and two reports are byte-identical."""

from __future__ import annotations

import csv
import json

import gymnasium as gym
import numpy as np
import pytest
from rliable import library, metrics

import saac  # noqa: F401  (registers saac/CueRecall-v0)
from saac.bench import from_preset, report
from saac.bench.__main__ import main
from saac.bench.protocol import claim_results
from saac.bench.runner import run_dir, write_json
from saac.eval.aggregate import RANDOM_SCORES, probability_of_improvement, score_distribution
from saac.eval.seeds import SeedPlan

ENVS = ["saac/CueRecall-v0", "CartPole-v1"]
MODELS = ["SA3C", "A3C-LSTM", "NN-A3C"]  # the baseline (A3C-LSTM) is not the first model
REPS = 200
# test scores per model, run, env (one list per run: 3 test seeds); SA3C's are its vote5 scores
SCORES = {
    "SA3C": [
        [[0.9, 1.0, 0.8], [120.0, 150.0, 90.0]],
        [[0.5, 0.6, 0.7], [60.0, 80.0, 70.0]],
        [[1.0, 1.0, 1.0], [200.0, 180.0, 190.0]],
    ],
    "A3C-LSTM": [
        [[0.2, 0.3, 0.1], [30.0, 20.0, 25.0]],
        [[0.4, 0.4, 0.4], [50.0, 40.0, 45.0]],
        [[0.1, 0.0, 0.2], [10.0, 15.0, 20.0]],
    ],
    "NN-A3C": [
        [[0.6, 0.5, 0.4], [90.0, 100.0, 80.0]],
        [[0.3, 0.2, 0.4], [40.0, 45.0, 35.0]],
        [[0.7, 0.8, 0.9], [110.0, 100.0, 120.0]],
    ],
}
BOUNDS = {"saac/CueRecall-v0": [0.0, 1.0], "CartPole-v1": [10.0, 500.0], "unused/Env-v0": [0.0, 1.0]}


def hand_made(folder, scores=SCORES):
    cfg = from_preset("demo", models=list(scores), envs=ENVS, env_kwargs={}, runs=3, test_seeds=3, test_episodes=2,
                      schemes=["map", "vote5"], table_scheme="vote5")  # fmt: skip
    claim_results(cfg, folder)
    for m, runs in scores.items():
        scheme = "vote5" if m == "SA3C" else "map"
        for r, per_env in enumerate(runs):
            for env, tests in zip(ENVS, per_env):
                d = run_dir(folder, env, m, r)
                write_json(
                    d / "state.json",
                    {"env": env, "model": m, "run": r, "status": "done", "history": [], "tests": {scheme: tests}},
                )
    return cfg


def normalised(bounds=BOUNDS, scores=SCORES):
    """The (runs x envs) matrix per model, computed here with numpy."""
    low = np.array([bounds[e][0] for e in ENVS])
    high = np.array([bounds[e][1] for e in ENVS])
    return {m: (np.mean(np.array(runs), axis=2) - low) / (high - low) for m, runs in scores.items()}


def rows(path):
    return list(csv.DictReader(path.open()))


def test_iqm_its_ci_and_the_probability_of_improvement_are_rliables_on_the_normalised_matrix(tmp_path):
    hand_made(tmp_path)
    rep = report(tmp_path, plots=False, score_bounds=BOUNDS, reps=REPS, seed=3)
    x = normalised()
    assert x["A3C-LSTM"].shape == (3, 2)
    # the normalised scores on disk are the matrix above, and the bounds are the given ones
    for row in rows(tmp_path / "report" / "aggregate_scores.csv"):
        j = ENVS.index(row["env"])
        assert float(row["normalised"]) == pytest.approx(x[row["model"]][int(row["run"]), j], abs=1e-10)
        assert [float(row["low"]), float(row["high"])] == BOUNDS[row["env"]]
    np.random.seed(3)
    points, cis = library.get_interval_estimates(x, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=REPS)
    np.random.seed(3)
    pairs = {m: [x[m], x["A3C-LSTM"]] for m in ("SA3C", "NN-A3C")}
    p_points, p_cis = library.get_interval_estimates(
        pairs, lambda a, b: np.array([metrics.probability_of_improvement(a, b)]), reps=REPS
    )
    got = {r["model"]: r for r in rows(tmp_path / "report" / "aggregate.csv")}
    assert list(got) == MODELS and {r["baseline"] for r in got.values()} == {"A3C-LSTM"}
    for m in MODELS:
        # IQM: the mean of the middle half of the 6 run x env scores (25% trimmed: 1 cut at each end)
        assert float(got[m]["iqm"]) == pytest.approx(np.sort(x[m].ravel())[1:-1].mean(), abs=1e-10)
        np.testing.assert_allclose(
            [float(got[m][k]) for k in ("iqm", "iqm_low", "iqm_high")], [points[m][0], *cis[m][:, 0]], atol=1e-10
        )
        assert got[m]["runs"] == "0;1;2" and got[m]["n_runs"] == "3" and got[m]["n_envs"] == "2"
        assert float(got[m]["iqm_low"]) < float(got[m]["iqm_high"])  # a CI with width: the seed matters
    assert got["A3C-LSTM"]["p_improvement"] == ""
    for m in pairs:
        p = [float(got[m][k]) for k in ("p_improvement", "p_low", "p_high")]
        np.testing.assert_allclose(p, [p_points[m][0], *p_cis[m][:, 0]], atol=1e-10)
    # SA3C beats A3C-LSTM in every run on both envs
    assert float(got["SA3C"]["p_improvement"]) == 1.0
    assert rep.aggregate.startswith("IQM of normalised scores over 3 run(s) x 2 env(s)")
    assert "| SA3C | 3 (runs 0, 1, 2) | " in rep.aggregate and "P(X > A3C-LSTM)" in rep.aggregate
    assert "Normalisation: given bounds" in rep.aggregate and "| CartPole-v1 | 10 | 500 | given |" in rep.aggregate
    assert not (tmp_path / RANDOM_SCORES).exists()  # given bounds: no random policy is played


def test_the_numpy_improvement_and_profile_are_rliables():
    rng = np.random.default_rng(0)
    for _ in range(20):
        x, y = rng.integers(0, 4, (5, 3)).astype(float), rng.integers(0, 4, (4, 3)).astype(float)  # ties on purpose
        assert probability_of_improvement(x, y) == pytest.approx(metrics.probability_of_improvement(x, y), abs=1e-12)
        assert probability_of_improvement(x, x) == 0.5
        taus = np.linspace(0, 3, 13)
        np.testing.assert_array_equal(score_distribution(x, taus), library.score_distributions(x, taus))


def test_min_max_bounds_are_the_random_policys_score_and_the_best_run_and_the_cache_is_reused(tmp_path):
    cfg = hand_made(tmp_path)
    rep = report(tmp_path, plots=False, reps=REPS)
    cache = json.loads((tmp_path / RANDOM_SCORES).read_text())
    seeds = SeedPlan(cfg.seed, cfg.n_envs, cfg.test_seeds).test
    for j, env_id in enumerate(ENVS):
        env, per_seed = gym.make(env_id), []
        for seed in seeds:  # the random policy played here by hand, as the tests play: seed, then continue
            env.action_space.seed(seed)
            returns = []
            for ep in range(cfg.test_episodes):
                env.reset(seed=seed if ep == 0 else None)
                total, done = 0.0, False
                while not done:
                    _, reward, term, trunc, _ = env.step(env.action_space.sample())
                    total, done = total + float(reward), term or trunc
                returns.append(total)
            per_seed.append(np.mean(returns))
        assert cache[env_id]["per_seed"] == pytest.approx(per_seed) and cache[env_id]["seeds"] == seeds
        best = max(np.mean(run[j]) for runs in SCORES.values() for run in runs)
        for row in rows(tmp_path / "report" / "aggregate_scores.csv"):
            if row["env"] == env_id:
                assert float(row["low"]) == pytest.approx(np.mean(per_seed)) and float(row["high"]) == pytest.approx(best)
    assert "Normalisation: min-max" in rep.aggregate and "best run (SA3C run 2)" in rep.aggregate
    # the next report reads the cache instead of playing again
    cache["CartPole-v1"]["score"] = 12.5
    write_json(tmp_path / RANDOM_SCORES, cache)
    rep = report(tmp_path, plots=False, reps=REPS)
    assert "| CartPole-v1 | 12.5 | 190 |" in rep.aggregate
    assert all(float(r["low"]) == 12.5 for r in rows(tmp_path / "report" / "aggregate_scores.csv") if r["env"] == "CartPole-v1")


def test_the_report_is_identical_when_run_twice_and_leaves_the_global_rng_alone(tmp_path):
    hand_made(tmp_path)
    names = ["aggregate.md", "aggregate.csv", "aggregate_scores.csv", "performance_profile.csv"]
    np.random.seed(123)
    expected = np.random.random()
    np.random.seed(123)
    first = report(tmp_path, plots=True, reps=REPS)
    assert np.random.random() == expected  # the bootstrap's seeding did not touch the caller's stream
    before = {n: (tmp_path / "report" / n).read_bytes() for n in names}
    second = report(tmp_path, plots=True, reps=REPS)
    assert {n: (tmp_path / "report" / n).read_bytes() for n in names} == before
    assert first.aggregate == second.aggregate
    for png in ("aggregate_iqm.png", "performance_profile.png"):
        assert (tmp_path / "report" / png).stat().st_size > 1000 and tmp_path / "report" / png in second.files
    profile = [r for r in rows(tmp_path / "report" / "performance_profile.csv") if r["model"] == "SA3C"]
    assert len(profile) == 51 and float(profile[0]["tau"]) == 0.0 and float(profile[-1]["tau"]) == 1.0


def test_models_enter_with_the_common_number_of_runs_and_the_report_says_which(tmp_path):
    scores = {m: runs if m != "NN-A3C" else runs[:2] for m, runs in SCORES.items()}
    hand_made(tmp_path, scores)
    rep = report(tmp_path, plots=False, score_bounds=BOUNDS, reps=REPS)
    got = {r["model"]: r for r in rows(tmp_path / "report" / "aggregate.csv")}
    assert {m: r["runs"] for m, r in got.items()} == {"SA3C": "0;1", "A3C-LSTM": "0;1", "NN-A3C": "0;1"}
    assert "Runs left out to equalise the count: SA3C: 1 (run 2); A3C-LSTM: 1 (run 2)." in rep.aggregate
    x = {m: v[:2] for m, v in normalised().items()}
    np.random.seed(0)
    _, cis = library.get_interval_estimates(x, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=REPS)
    assert [float(got[m]["iqm_low"]) for m in MODELS] == pytest.approx([cis[m][0, 0] for m in MODELS], abs=1e-10)


def test_bad_settings_raise_naming_the_setting(tmp_path):
    hand_made(tmp_path)
    with pytest.raises(ValueError, match="baseline 'DDPG' is not a model"):
        report(tmp_path, plots=False, baseline="DDPG", reps=REPS)
    with pytest.raises(ValueError, match=r"score_bounds has no \[low, high\] for env\(s\) \['CartPole-v1'\]"):
        report(tmp_path, plots=False, score_bounds={"saac/CueRecall-v0": [0.0, 1.0]}, reps=REPS)
    with pytest.raises(ValueError, match=r"score_bounds\['CartPole-v1'\] must have high > low"):
        report(tmp_path, plots=False, score_bounds={**BOUNDS, "CartPole-v1": [5.0, 5.0]}, reps=REPS)
    # a baseline that is in the folder is used
    rep = report(tmp_path, plots=False, baseline="NN-A3C", score_bounds=BOUNDS, reps=REPS)
    assert "P(X > NN-A3C)" in rep.aggregate


def test_the_cli_prints_the_aggregate(tmp_path, capsys):
    hand_made(tmp_path)
    bounds = tmp_path / "bounds.json"
    bounds.write_text(json.dumps(BOUNDS))
    assert main(["report", str(tmp_path), "--no-plots", "--reps", "50", "--score-bounds", str(bounds), "--baseline", "SA3C"]) == 0
    out = capsys.readouterr().out
    assert "Aggregate over runs and envs (rliable)" in out and "P(X > SA3C)" in out
    assert main(["report", str(tmp_path), "--no-plots", "--reps", "50", "--baseline", "PN-DDPG"]) == 2
    assert "baseline 'PN-DDPG'" in capsys.readouterr().err


def test_envs_reports_the_runs_on_those_envs_only_normalised_as_in_the_whole_report(tmp_path):
    hand_made(tmp_path)
    whole = report(tmp_path, tmp_path / "whole", plots=False, reps=REPS)
    rep = report(tmp_path, tmp_path / "one", plots=False, reps=REPS, envs=["CartPole-v1"])
    assert "CartPole-v1" in rep.table2 and "saac/CueRecall-v0" not in rep.table2 and "saac/CueRecall-v0" in whole.table2
    assert "over 3 run(s) x 1 env(s)" in rep.aggregate
    got = {r["model"]: r for r in rows(tmp_path / "one" / "aggregate.csv")}
    cartpole = [line for line in whole.aggregate.splitlines() if line.startswith("| CartPole-v1 |")]
    assert len(cartpole) == 1 and cartpole[0] in rep.aggregate.splitlines()  # normalised as in the whole folder's report
    x = {m: v[:, 1:] for m, v in normalised().items()}  # CartPole's column
    np.random.seed(0)
    _, cis = library.get_interval_estimates(x, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=REPS)
    one = report(tmp_path, tmp_path / "given", plots=False, reps=REPS, envs=["CartPole-v1"], score_bounds=BOUNDS)
    given = {r["model"]: r for r in rows(tmp_path / "given" / "aggregate.csv")}
    assert [float(given[m]["iqm_low"]) for m in MODELS] == pytest.approx([cis[m][0, 0] for m in MODELS], abs=1e-10)
    assert one.table2 == rep.table2 and set(got) == set(MODELS)
    with pytest.raises(ValueError, match=r"envs \(of the folder's runs\) must be one of"):
        report(tmp_path, plots=False, reps=REPS, envs=["Pong-v5"])
    assert (
        main(["report", str(tmp_path), "--no-plots", "--reps", "50", "--envs", "CartPole-v1", "--out", str(tmp_path / "cli")])
        == 0
    )
    assert {r["env"] for r in rows(tmp_path / "cli" / "table2.csv")} == {"CartPole-v1"}
