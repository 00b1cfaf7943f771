"""The ``dqn`` preset end to end at a tiny budget: DQN, SA-DQN and NN-DQN trained by the protocol on
real MinAtar games (saac's native vector env) with MinAtar's DQN settings and network, validated
and tested under their schemes, SA-DQN's value variance probed, and the rliable aggregate with
P(X > DQN)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

import saac
from saac.algos.dqn.settings import MINATAR_DQN
from saac.bench import RunOptions, from_preset, report, run
from saac.bench.config import preset_table, validate
from saac.bench.runner import ProtocolRun, read_json, run_dir
from saac.policies.minatar import MinAtarConvTrunk

INLINE = RunOptions(executor="inline", progress=False)
GAMES = ["saac/MinAtar-Breakout-v0", "saac/MinAtar-SpaceInvaders-v0"]
TINY = dict(runs=1, frames=600, learning_starts=100, buffer_size=1_000, val_every=300, val_episodes=1, test_seeds=2,
            test_episodes=1, max_eval_steps=60, variance_checkpoints=2, variance_steps=20, vote_states=2)  # fmt: skip


SOURCE_OF = {
    "frames": (5_000_000, "MinAtar (examples/dqn.py: NUM_FRAMES 5M)"),
    "n_envs": (1, "MinAtar (examples/dqn.py: one env)"),
    "n_steps": (1, "MinAtar (examples/dqn.py: TRAINING_FREQ 1"),
    "gradient_steps": (1, "MinAtar (examples/dqn.py: one minibatch"),
    "learning_rate": (2.5e-4, "MinAtar (examples/dqn.py: STEP_SIZE 2.5e-4)"),
    "gamma": (0.99, "MinAtar (examples/dqn.py: GAMMA 0.99)"),
    "buffer_size": (100_000, "MinAtar (examples/dqn.py: REPLAY_BUFFER_SIZE 100k)"),
    "batch_size": (32, "MinAtar (examples/dqn.py: BATCH_SIZE 32)"),
    "learning_starts": (5_000, "MinAtar (examples/dqn.py: REPLAY_START_SIZE 5000"),
    "dqn_defaults": ("minatar", "MinAtar (examples/dqn.py): centered RMSprop alpha 0.95, momentum 0.95, eps 0.01"),
    "trunk": ("minatar_conv", "MinAtar (examples/dqn.py: one 16-filter 3x3 conv"),
    "net_arch": ([128], "MinAtar (examples/dqn.py: one 128-unit hidden layer"),
    "neg_log_var": (4.0, "paper code (s = 4"),
    "envs": (GAMES, "ours: two MinAtar games with published DQN curves"),
    "env_kwargs": ({}, "each game's minimal action set"),
    "table_scheme": ("map", "ours: the greedy MAP policy"),
}
"""What the ``dqn`` preset's table must say: each setting's value and the words of its source
(MinAtar's ``examples/dqn.py`` constant for the numbers taken from it)."""


def test_the_dqn_preset_is_minatars_dqn_with_each_settings_source(tmp_path):
    cfg = from_preset("dqn")
    rows = {name: (value, source) for name, value, source in preset_table("dqn")}
    assert cfg.models == ["DQN", "SA-DQN", "NN-DQN", "Greedy-DQN", "Eps10k-DQN"] and cfg.envs == GAMES and cfg.runs == 5
    assert (cfg.n_envs, cfg.n_steps, cfg.gradient_steps, cfg.total_frames) == (1, 1, 1, 5_000_000)  # an update per frame
    assert (cfg.learning_rate, cfg.buffer_size, cfg.batch_size, cfg.learning_starts, cfg.gamma) == (
        2.5e-4,
        100_000,
        32,
        5_000,
        0.99,
    )
    assert (cfg.trunk, cfg.net_arch, cfg.neg_log_var, cfg.dqn_defaults) == ("minatar_conv", [128], 4.0, "minatar")
    # each setting's row: its value and a source that says where that value comes from (not "ours" by default)
    for name, (value, says) in SOURCE_OF.items():
        assert rows[name][0] == value, name
        assert says in rows[name][1], (name, rows[name][1])
    assert "full set" not in rows["envs"][1]
    # the models the protocol builds: MinAtar's network and optimiser, s = 4, DQN's epsilon schedule
    env = saac.MinAtarVecEnv(GAMES[0], 1, seed=0)
    built = {name: ProtocolRun(cfg, GAMES[0], name, 0, tmp_path / name).new_model(env) for name in cfg.models}
    for model in built.values():
        group = model.policy.optimizer.param_groups[0]
        assert isinstance(model.policy.optimizer, torch.optim.RMSprop) and group["centered"] and group["momentum"] == 0.95
        assert isinstance(model.q_net.features_extractor, MinAtarConvTrunk)
        assert (model.target_update_interval, model.max_grad_norm, model.train_freq.frequency) == (1_000, math.inf, 1)
    assert built["SA-DQN"].q_net.sa.sigma == pytest.approx(math.exp(-2.0)) and built["SA-DQN"].q_net.sa.out_features == 128
    assert (built["DQN"].exploration_initial_eps, built["DQN"].exploration_final_eps, built["DQN"].exploration_steps) == (
        MINATAR_DQN.exploration_initial_eps, MINATAR_DQN.exploration_final_eps, MINATAR_DQN.exploration_steps)  # fmt: skip
    for name in ("SA-DQN", "NN-DQN", "Greedy-DQN"):
        assert built[name].exploration_initial_eps == built[name].exploration_final_eps == 0.0
    assert not built["Greedy-DQN"].epsilon_greedy and not built["Greedy-DQN"].policy.explores  # no epsilon, no noise
    short = built["Eps10k-DQN"]
    assert (short.exploration_initial_eps, short.exploration_final_eps, short.exploration_steps) == (1.0, 0.01, 10_000)
    assert "Greedy-DQN" in rows["models"][1] and "Eps10k-DQN" in rows["models"][1]
    env.close()


def test_the_dqn_family_runs_the_protocol_on_minatar_and_aggregates(tmp_path):
    cfg = from_preset("dqn", **TINY)
    out = run(cfg, tmp_path, INLINE)
    assert len(out) == 10 and all(o["status"] == "done" for o in out)
    for env in GAMES:
        for model in cfg.models:
            d = run_dir(tmp_path, env, model, 0)
            state = read_json(d / "state.json")
            assert state["frames"] == 600 and [h["update"] for h in state["history"]] == [0, 300, 600]
            assert sorted(state["tests"]) == (["map", "sample", "vote5"] if model == "SA-DQN" else ["map"])
            assert (d / "probes" / "votes.npz").exists() == (model == "SA-DQN")
            # how often the behaviour action leaves the greedy one: at every validation and on the tested checkpoint
            rates = [h["greedy_disagreement"] for h in state["history"]] + [state["greedy_disagreement"]]
            assert all(0.0 <= r <= 1.0 for r in rates)
            if model == "Greedy-DQN":
                assert rates == [0.0] * 4
            if model == "DQN":  # epsilon near 1 at frame 300 (its schedule: 100k frames after learning_starts)
                assert rates[1] > 0.3
            trained = saac.DQN.load(d / state["best"]["checkpoint"])
            assert trained.policy.q_net.head.out_features == {"Breakout": 3, "SpaceInvaders": 4}[env.split("-")[1]]
        probes = sorted((run_dir(tmp_path, env, "SA-DQN", 0) / "probes").glob("variance_*.npz"))
        assert len(probes) == 2  # Fig. 4's checkpoints: the first and the last
        values = np.load(probes[-1])["values"]  # max_a Q over 5 sampled activations at each step
        assert values.shape[1] == 5 and np.isfinite(values).all() and (values.var(axis=1) > 0).any()
    rep = report(tmp_path, plots=True, reps=50)
    assert all(f"| {env} |" in rep.table2 for env in GAMES)
    assert "| model | runs used | IQM | 95% CI | P(X > DQN) | 95% CI |" in rep.aggregate  # the baseline: the first model
    assert any(f.name == "aggregate_iqm.png" for f in rep.files)


def test_a_dqn_model_on_a_box_env_fails_before_training():
    cfg = from_preset("dqn", **TINY, envs=["Pendulum-v1"])
    with pytest.raises(ValueError, match="model 'DQN' needs a Discrete action space"):
        validate(cfg)
    with pytest.raises(ValueError, match=r"dqn_defaults must be one of \('sb3', 'minatar', 'revisiting_rainbow'\)"):
        validate(from_preset("dqn", dqn_defaults="nature"))


def test_the_qrdqn_models_run_the_protocol_on_minatar_and_aggregate(tmp_path):
    # the QR-DQN twins of the family (saac.QRDQN) under the dqn preset's settings, on one game
    models, env_id = ["QRDQN", "SA-QRDQN", "NN-QRDQN"], GAMES[0]
    few = {name: {"n_quantiles": 10} for name in models}  # sb3-contrib's 200 would take most of the test's time
    cfg = from_preset("dqn", **{**TINY, "models": models, "envs": [env_id], "model_policy_kwargs": few})
    env = saac.MinAtarVecEnv(env_id, 1, seed=0)
    built = {name: ProtocolRun(cfg, env_id, name, 0, tmp_path / "built" / name).new_model(env) for name in models}
    for name, model in built.items():
        assert type(model) is saac.QRDQN and model.variant_name == name
        assert isinstance(model.policy.optimizer, torch.optim.RMSprop) and model.policy.optimizer.param_groups[0]["centered"]
        assert isinstance(model.quantile_net.features_extractor, MinAtarConvTrunk)
        assert (model.target_update_interval, model.learning_starts, model.batch_size, model.n_quantiles) == (1_000, 100, 32, 10)
    assert built["SA-QRDQN"].quantile_net.sa.sigma == pytest.approx(math.exp(-2.0))
    assert built["NN-QRDQN"].quantile_net.noisy_layers() and not built["QRDQN"].quantile_net.noisy_layers()
    assert (built["QRDQN"].exploration_initial_eps, built["QRDQN"].exploration_steps) == (1.0, MINATAR_DQN.exploration_steps)
    assert built["SA-QRDQN"].exploration_initial_eps == built["NN-QRDQN"].exploration_initial_eps == 0.0
    env.close()
    out = run(cfg, tmp_path / "runs", INLINE)
    assert len(out) == 3 and all(o["status"] == "done" for o in out)
    for name in models:
        d = run_dir(tmp_path / "runs", env_id, name, 0)
        state = read_json(d / "state.json")
        assert state["frames"] == 600 and [h["update"] for h in state["history"]] == [0, 300, 600]
        assert sorted(state["tests"]) == (["map", "sample", "vote5"] if name == "SA-QRDQN" else ["map"])
        trained = saac.QRDQN.load(d / state["best"]["checkpoint"])
        assert trained.variant_name == name and trained.policy.quantile_net.head.out_features == 3 * trained.n_quantiles
    probes = sorted((run_dir(tmp_path / "runs", env_id, "SA-QRDQN", 0) / "probes").glob("variance_*.npz"))
    values = np.load(probes[-1])["values"]  # max_a Q (the quantiles' mean) over 5 sampled activations
    assert len(probes) == 2 and values.shape[1] == 5 and np.isfinite(values).all() and (values.var(axis=1) > 0).any()
    rep = report(tmp_path / "runs", reps=50)
    assert f"| {env_id} |" in rep.table2 and "P(X > QRDQN)" in rep.aggregate
