"""The ``minatar`` preset end to end at a tiny budget: real MinAtar games, MinAtar's trunk in
every model, Table 2 and the rliable aggregate over two games."""

from __future__ import annotations

from saac.bench import RunOptions, from_preset, report, run
from saac.bench.runner import read_json, run_dir
from saac.policies import MinAtarTrunk

INLINE = RunOptions(executor="inline", progress=False)
GAMES = ["saac/MinAtar-Breakout-v0", "saac/MinAtar-SpaceInvaders-v0"]


def test_the_minatar_preset_runs_the_protocol_and_aggregates(tmp_path):
    cfg = from_preset("minatar", models=["A3C-LSTM", "SA3C", "NN-A3C"], envs=GAMES, runs=1, updates=4, val_every=2,
                      val_episodes=1, test_seeds=2, test_episodes=1, max_eval_steps=60, schemes=["map", "vote5"],
                      variance_checkpoints=2, variance_steps=20, vote_states=2)  # fmt: skip
    out = run(cfg, tmp_path, INLINE)
    assert len(out) == 6 and all(o["status"] == "done" for o in out)
    import saac

    for env in GAMES:
        for model in ("A3C-LSTM", "SA3C", "NN-A3C"):
            d = run_dir(tmp_path, env, model, 0)
            state = read_json(d / "state.json")
            assert state["frames"] == 4 * 16 * 5 and [h["update"] for h in state["history"]] == [0, 2, 4]
            assert sorted(state["tests"]) == (["map", "vote5"] if model == "SA3C" else ["map"])
            trained = saac.RecurrentA2C.load(d / state["best"]["checkpoint"])
            assert isinstance(trained.policy.features_extractor, MinAtarTrunk)
            assert trained.policy.lstm_hidden_size == 128 and trained.n_steps == 5 and trained.gamma == 0.99
    rep = report(tmp_path, plots=True, reps=50)
    assert all(f"| {env} |" in rep.table2 for env in GAMES)
    assert "IQM of normalised scores over 1 run(s) x 2 env(s)" in rep.aggregate
    # MinAtar's published curves beside Table 2: 320 frames is before their first read point
    assert "| saac/MinAtar-Breakout-v0 | 320 | " in (tmp_path / "report" / "published.md").read_text()
    for name in ("aggregate_iqm.png", "performance_profile.png", "fig2_training_saac-MinAtar-Breakout-v0.png", "published.csv"):
        assert any(f.name == name for f in rep.files), name


def test_the_minatar_study_preset_runs_its_five_models_at_the_papers_noise(tmp_path):
    cfg = from_preset("minatar-study", envs=["saac/MinAtar-Freeway-v0"], runs=1, updates=2, val_every=1, val_episodes=1,
                      test_seeds=2, test_episodes=1, max_eval_steps=40, variance_checkpoints=0, vote_states=0)  # fmt: skip
    assert (cfg.n_envs, cfg.n_steps, cfg.runs, cfg.frames, cfg.neg_log_var) == (16, 5, 1, 2_000_000, 4.0)
    out = run(cfg, tmp_path, INLINE)
    assert len(out) == 5 and all(o["status"] == "done" for o in out)
    import saac

    for model in ("A3C-LSTM", "SA3C", "FSA3C", "HPA3C", "NN-A3C"):
        d = run_dir(tmp_path, "saac/MinAtar-Freeway-v0", model, 0)
        state = read_json(d / "state.json")
        assert state["frames"] == 2 * 16 * 5
        trained = saac.RecurrentA2C.load(d / state["best"]["checkpoint"])
        kwargs = trained.policy_kwargs
        if model in ("SA3C", "FSA3C", "HPA3C"):
            assert kwargs["neg_log_var"] == 4.0
        assert kwargs.get("crelu", False) == (model == "HPA3C")
    rep = report(tmp_path, plots=False, reps=20)
    assert "| saac/MinAtar-Freeway-v0 |" in rep.table2
