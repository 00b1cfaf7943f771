"""The protocol on the ACER family (Table 4's right half): real saac.ACER training in the
protocol, early stop once solved, the probes of SACER's sampled activations, and the checks before
training."""

from __future__ import annotations

import gymnasium as gym
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from saac.bench import RunOptions, from_preset, report, run
from saac.bench.config import preset_table, validate
from saac.bench.runner import ProtocolRun, read_json, run_dir
from tests.bench.thresholds import crossing, untrained_score

INLINE = RunOptions(executor="inline", progress=False)
SMALL_LSTM = {m: {"lstm": True, "lstm_hidden_size": 16} for m in ("ACER", "SACER", "NN-ACER")}
TINY = dict(envs=["CartPole-v1"], env_kwargs={}, runs=1, updates=6, n_envs=2, n_steps=10, learning_starts=20, buffer_size=400,
            val_every=2, val_episodes=1, solve_episodes=None, net_arch=[16], head_dim=16, model_policy_kwargs=SMALL_LSTM,
            test_seeds=2, max_eval_steps=50)  # fmt: skip


def test_the_acer_preset_has_an_lstm_16_envs_the_indicator_bar_and_exact_replayed_weights(tmp_path):
    cfg = from_preset("acer")
    rows = {name: (value, source) for name, value, source in preset_table("acer")}
    assert rows["n_envs"][0] == 16 and cfg.total_frames == 10_000 * 16 * 20  # 10K iterations = 3.2M frames
    says = {"n_envs": "Wang et al. 2017: 16 actor-learner threads", "env_kwargs": "cut_bar=False keeps CarRacing's indicator bar",
            "model_policy_kwargs": "an LSTMCell of 512", "replay_noise": "ours (the exact importance weight",
            "lr_schedule": "reference code (OpenAI baselines' ACER: lrschedule='linear'",
            "learning_starts": "reference code (baselines' ACER: replay_start=10000"}  # fmt: skip
    for name, words in says.items():  # each setting's own source, in words that name its value
        assert words in rows[name][1], (name, rows[name][1])
    # solved: the mean of the validation's own 10 greedy episodes reaches 900 (Table 4)
    assert (cfg.val_episodes, cfg.solve_episodes, cfg.solve_at) == (10, 10, 900.0)
    assert rows["replay_noise"][0] == "stored" and rows["lr_schedule"][0] == "linear"
    # the models the protocol builds: an LSTMCell of 512, the decay over the budget, the stored noise
    env = DummyVecEnv([lambda: gym.make("saac/CarRacing-v0", **cfg.env_kwargs)])
    for name in cfg.models:
        model = ProtocolRun(cfg, "saac/CarRacing-v0", name, 0, tmp_path / name).new_model(env)
        assert model.policy.lstm and model.policy.net.lstm.hidden_size == 512
        assert (model.replay_noise, model.lr_decay_steps, model.replay_start) == ("stored", 3_200_000, 10_000)
    env.close()
    # the bar kept: the frame is resized from all 96 rows, the bottom 12 (the gauges) included
    kept, cut = gym.make("saac/CarRacing-v0", **cfg.env_kwargs), gym.make("saac/CarRacing-v0")
    assert kept.get_wrapper_attr("crop") == (0, 96, 0, 96) and cut.get_wrapper_attr("crop") == (0, 84, 0, 96)
    kept.close()
    cut.close()


def test_the_acer_minatar_preset_runs_the_acer_family_on_the_study_games_with_minatars_trunk(tmp_path):
    from saac.bench.config import MINATAR_STUDY_FRAMES, STUDY_GAMES
    from saac.policies.minatar import MinAtarTrunk

    cfg = from_preset("acer-minatar")
    assert cfg.envs == list(STUDY_GAMES) and cfg.total_frames == MINATAR_STUDY_FRAMES == from_preset("minatar-study").frames
    assert (cfg.models, cfg.runs, cfg.neg_log_var, cfg.replay_noise) == (["ACER", "SACER", "NN-ACER"], 5, 4.0, "stored")
    assert abs(cfg.val_every * cfg.n_envs * cfg.n_steps - 100_000) < cfg.n_envs * cfg.n_steps  # every ~100k frames
    rows = {name: (value, source) for name, value, source in preset_table("acer-minatar")}
    says = {"models": "the paper's ACER family: ACER, SACER, NoisyNet-ACER", "envs": "two MinAtar games",
            "frames": "the A3C study's frames", "trunk": "MinAtar's network (Young & Tian 2019: 16 3x3 filters, a 128 layer)",
            "replay_ratio": "ACER's common defaults", "lr_schedule": "lrschedule='linear'", "neg_log_var": "paper code (s = 4"}  # fmt: skip
    for name, words in says.items():
        assert words in rows[name][1], (name, rows[name][1])
    tiny = from_preset("acer-minatar", envs=[STUDY_GAMES[0]], runs=1, updates=3, learning_starts=320, buffer_size=1_000,
                       val_every=1, val_episodes=1, test_seeds=2, test_episodes=1, max_eval_steps=40)  # fmt: skip
    out = run(tiny, tmp_path, INLINE)
    assert len(out) == 3 and all(o["status"] == "done" for o in out)
    import saac

    for model in cfg.models:
        state = read_json(run_dir(tmp_path, STUDY_GAMES[0], model, 0) / "state.json")
        assert state["frames"] == 3 * 16 * 20 and sorted(state["tests"]) == (
            ["map", "sample", "vote5"] if model == "SACER" else ["map"]
        )
        trained = saac.ACER.load(run_dir(tmp_path, STUDY_GAMES[0], model, 0) / state["best"]["checkpoint"])
        assert isinstance(trained.policy.net.features_extractor, MinAtarTrunk) and trained.policy.latent_dim == 128
        assert trained.policy.lstm is False and trained.lr_decay_steps == 3 * 16 * 20  # feed-forward; the decay spans the budget
        if model == "SACER":
            assert trained.policy.neg_log_var == 4.0
    assert "| saac/MinAtar-Breakout-v0 |" in report(tmp_path, plots=False, reps=20).table2


def test_the_acer_minatar_t5_preset_is_acer_minatar_with_the_a3c_studys_segments_validated_at_the_same_frames(tmp_path):
    from saac.bench.config import MINATAR_STUDY_T_MAX

    t5, t20 = from_preset("acer-minatar-t5"), from_preset("acer-minatar")
    assert t5.n_steps == MINATAR_STUDY_T_MAX == from_preset("minatar-study").n_steps == 5 and t20.n_steps == 20
    differ = {k for k, v in t5.identity().items() if t20.identity()[k] != v}
    assert differ == {"n_steps", "val_every"}  # everything else is acer-minatar's
    assert t5.val_every * t5.n_envs * t5.n_steps == t20.val_every * t20.n_envs * t20.n_steps == 99_840
    assert "t_max 5" in dict((n, s) for n, _, s in preset_table("acer-minatar-t5"))["n_steps"]
    tiny = from_preset("acer-minatar-t5", models=["SACER"], envs=["saac/MinAtar-Asterix-v0"], runs=1, updates=4,
                       learning_starts=80, buffer_size=1_000, val_every=2, val_episodes=1, test_seeds=2, test_episodes=1,
                       max_eval_steps=40)  # fmt: skip
    (out,) = run(tiny, tmp_path, INLINE)
    state = read_json(run_dir(tmp_path, "saac/MinAtar-Asterix-v0", "SACER", 0) / "state.json")
    assert out["status"] == "done" and state["frames"] == 4 * 16 * 5 and sorted(state["tests"]) == ["map", "sample", "vote5"]


def test_a_constant_learning_rate_in_the_protocol_is_no_decay_and_a_bad_schedule_raises(tmp_path):
    env = DummyVecEnv([lambda: gym.make("CartPole-v1")] * 2)
    cfg = from_preset("acer", **TINY, lr_schedule="constant", replay_noise="fresh")
    model = ProtocolRun(cfg, "CartPole-v1", "SACER", 0, tmp_path).new_model(env)
    assert (model.lr_decay_steps, model.replay_noise) == (None, "fresh")
    bad = from_preset("acer", **TINY, lr_schedule="cosine")
    with pytest.raises(ValueError, match=r"lr_schedule must be one of \('constant', 'linear'\), got 'cosine'"):
        ProtocolRun(bad, "CartPole-v1", "SACER", 0, tmp_path).new_model(env)


def test_the_acer_family_runs_the_protocol_and_reports_table_4(tmp_path):
    # a threshold just above every model's untrained score: none solves at iteration 0, each where its history says
    base = from_preset("acer", **TINY)
    threshold = max(untrained_score(base, m, tmp_path) for m in base.models) + 0.05
    cfg = from_preset("acer", **TINY, solve_at=threshold, stop_when_solved=False, variance_checkpoints=2, variance_steps=20,
                      vote_states=2)  # fmt: skip
    tmp_path = tmp_path / "results"
    out = run(cfg, tmp_path, INLINE)
    assert sorted(o["model"] for o in out) == ["ACER", "NN-ACER", "SACER"] and all(o["status"] == "done" for o in out)
    solved = {}
    for model in ("ACER", "SACER", "NN-ACER"):
        d = run_dir(tmp_path, "CartPole-v1", model, 0)
        state = read_json(d / "state.json")
        assert [h["update"] for h in state["history"]] == [0, 2, 4, 6] and state["frames"] == 6 * 2 * 10
        solved[model] = next((h["update"] for h in state["history"] if h["val_mean"] >= threshold), None)
        assert (state["solved"] or {}).get("update") == solved[model] != 0
        assert sorted(state["tests"]) == (["map", "sample", "vote5"] if model == "SACER" else ["map"])
        assert (d / "probes" / "votes.npz").exists() == (model == "SACER")
    rep = report(tmp_path, plots=True, reps=50)
    for model, update in solved.items():
        assert (
            f"| CartPole-v1 | {model} | {threshold:g} | {update} | 1/1 |"
            if update is not None
            else f"| CartPole-v1 | {model} | {threshold:g} | not solved | 0/1 |"
        ) in rep.table4
    assert any(f.name == "fig2_training_CartPole-v1.png" for f in rep.files)


def test_stop_when_solved_ends_an_acer_run_at_its_first_solving_validation(tmp_path):
    run(
        from_preset("acer", **{**TINY, "updates": 12}, models=["SACER"], solve_at=None, stop_when_solved=False),
        tmp_path / "whole",
        INLINE,
    )
    whole = read_json(run_dir(tmp_path / "whole", "CartPole-v1", "SACER", 0) / "state.json")["history"]
    k, threshold = crossing(whole)  # where a run with this threshold solves
    cfg = from_preset("acer", **{**TINY, "updates": 40}, models=["SACER"], solve_at=threshold)  # the preset stops when solved
    run(cfg, tmp_path / "stop", INLINE)
    state = read_json(run_dir(tmp_path / "stop", "CartPole-v1", "SACER", 0) / "state.json")
    assert state["status"] == "done" and state["solved"]["update"] == k > 0
    # the same training up to there, then no more validations: stopped in the iteration after the solving one
    assert [(h["update"], h["val_mean"]) for h in state["history"]] == [
        (h["update"], h["val_mean"]) for h in whole if h["update"] <= k
    ]
    assert state["frames"] == k * 2 * 10


@pytest.mark.parametrize(
    "overrides,message",
    [
        (dict(envs=["Pendulum-v1"]), "model 'ACER' needs a Discrete action space"),
        (dict(replay_ratio=-1.0), "replay_ratio"),
    ],
)
def test_bad_acer_protocols_fail_before_training(tmp_path, overrides, message):
    cfg = from_preset("acer", **{**TINY, **overrides})
    with pytest.raises(ValueError, match=message):
        validate(cfg)
