"""The ``paper-code`` preset end to end at a tiny budget (its sizes shrunk to a MinAtar game):
every option that makes the A3C family run as the paper's public code ran it reaches the
trained models (docs/paper-code.md)."""

from __future__ import annotations

from saac.bench import RunOptions, from_preset, report, run
from saac.bench.runner import read_json, run_dir

INLINE = RunOptions(executor="inline", progress=False)
GAME = "saac/MinAtar-Breakout-v0"


def test_the_paper_code_preset_runs_the_protocol_with_every_option(tmp_path):
    cfg = from_preset("paper-code", envs=[GAME], runs=1, trunk="minatar", lstm_hidden_size=16, head_dim=16, n_envs=4, n_steps=5,
                      updates=2, val_every=1, test_seeds=2, max_eval_steps=30, schemes=["map", "sample"],
                      variance_checkpoints=0, vote_states=0)  # fmt: skip
    assert (cfg.lstm_init, cfg.prob_clamp, cfg.loss_norm, cfg.val_scheme, cfg.table_scheme) == (
        "torch", 1e-6, "episode", "sample", "sample")  # fmt: skip
    assert cfg.models == ["A3C-LSTM", "SA3C", "HPA3C", "NN-A3C"]  # their FSA3C runs were SA3C runs
    out = run(cfg, tmp_path, INLINE)
    assert len(out) == 4 and all(o["status"] == "done" for o in out)
    import saac

    for model in cfg.models:
        d = run_dir(tmp_path, GAME, model, 0)
        state = read_json(d / "state.json")
        assert [h["update"] for h in state["history"]] == [0, 1, 2]
        trained = saac.RecurrentA2C.load(d / state["best"]["checkpoint"])
        assert trained.loss_norm == "episode"
        policy = trained.policy
        assert (policy.lstm_init, policy.prob_clamp) == ("torch", 1e-6)
        assert policy.lstm.bias_ih.abs().max().item() > 0  # LSTMCell's own init, not Glorot's zero biases
        if model == "HPA3C":  # the README's HPA3C command: no --sig, the prior's s = 6; CReLU
            assert trained.policy_kwargs["neg_log_var"] == 6.0 and trained.policy_kwargs["crelu"] is True
        elif model == "SA3C":
            assert trained.policy_kwargs["neg_log_var"] == 4.0
        assert sorted(state["tests"]) == (["map", "sample"] if model in ("SA3C", "HPA3C") else ["map"])
    assert read_json(tmp_path / "config.json")["identity"]["val_scheme"] == "sample"
    rep = report(tmp_path, plots=False, reps=20)
    assert f"| {GAME} |" in rep.table2
