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
    for name in ("aggregate_iqm.png", "performance_profile.png", "fig2_training_saac-MinAtar-Breakout-v0.png"):
        assert any(f.name == name for f in rep.files), name
