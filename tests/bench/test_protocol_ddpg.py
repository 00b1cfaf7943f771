"""The protocol on the DDPG family (Table 4's left half): real saac.DDPG training on Pendulum,
the median iteration of solving over solve_episodes greedy episodes, early stop once solved, the
behaviour-action std at the start and the end of training, the preset's settings and their
sources, and the checks before training."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import torch

from saac.bench import PRESETS, RunOptions, from_preset, report, run
from saac.bench.__main__ import _protocol, main, parser
from saac.bench.config import SOURCES, preset_table, validate
from saac.bench.protocol import ConfigMismatch, claim_results, load_config
from saac.bench.report import collect, table4
from saac.bench.runner import ProtocolRun, read_json, row_solves, run_dir
from saac.eval.episodes import play
from saac.policies.ddpg_critic import DDPGCritic
from tests.bench.thresholds import crossing, first_solving, untrained_score

INLINE = RunOptions(executor="inline", progress=False)
TINY = dict(envs=["Pendulum-v1"], runs=1, updates=6, n_steps=50, learning_starts=100, val_every=2, net_arch=[16, 16],
            buffer_size=2_000, batch_size=32, test_seeds=2, max_eval_steps=50, solve_episodes=2)  # fmt: skip


def test_the_ddpg_family_runs_the_protocol_and_reports_table_4(tmp_path):
    # a threshold just above every model's untrained score: none solves at iteration 0, each where its history says
    base = from_preset("ddpg", **TINY, learning_rate=1e-3)  # an actor rate at which 6 iterations move the scores
    threshold = max(untrained_score(base, m, tmp_path) for m in base.models) + 1.0
    cfg = from_preset("ddpg", **TINY, learning_rate=1e-3, solve_at=threshold)
    tmp_path = tmp_path / "results"
    out = run(cfg, tmp_path, INLINE)
    assert sorted(o["model"] for o in out) == ["DDPG", "PN-DDPG", "SDDPG"] and all(o["status"] == "done" for o in out)
    solved = {}
    for model in ("DDPG", "SDDPG", "PN-DDPG"):
        state = read_json(run_dir(tmp_path, "Pendulum-v1", model, 0) / "state.json")
        assert [h["update"] for h in state["history"]] == [0, 2, 4, 6]
        solved[model] = first_solving(state["history"], threshold)
        assert state["frames"] == 6 * 50 and (state["solved"] or {}).get("update") == solved[model] != 0
        # SDDPG is tested under every scheme, the deterministic actors under MAP only
        assert sorted(state["tests"]) == (["map", "sample", "vote5"] if model == "SDDPG" else ["map"])
        assert len(state["tests"]["map"]) == 2
    # the behaviour-action std, at the start and the end of training: OU's stationary 0.38 (dt 1, clipped a little),
    # SDDPG keeps torch's final-layer init (the preset's model_policy_kwargs): its activations move the actions a little
    stds = {m: read_json(run_dir(tmp_path, "Pendulum-v1", m, 0) / "state.json")["behaviour_action_std"] for m in out_models(out)}
    assert all(set(v) == {"init", "final"} for v in stds.values())
    assert stds["DDPG"]["init"] == pytest.approx(0.38, rel=0.05) and 0.02 < stds["SDDPG"]["init"] < 0.1
    assert stds["PN-DDPG"]["init"] > 0.1
    rep = report(tmp_path, plots=True)
    for model, update in solved.items():
        assert (
            f"| Pendulum-v1 | {model} | {threshold:g} | {update} | 1/1 |"
            if update is not None
            else f"| Pendulum-v1 | {model} | {threshold:g} | not solved | 0/1 |"
        ) in rep.table4
    assert "the mean of 2 greedy episode(s) from the validation seed reached" in rep.table4
    assert f"| Pendulum-v1 | DDPG | {stds['DDPG']['init']:.4f} | {stds['DDPG']['final']:.4f} | 1 |" in rep.exploration
    assert (tmp_path / "report" / "table4.csv").exists() and (tmp_path / "report" / "fig2_training_Pendulum-v1.png").exists()
    assert (tmp_path / "report" / "exploration.csv").exists()


def test_the_ddpg_explore_preset_gives_each_env_its_own_budget_and_solve_threshold(tmp_path):
    from saac.bench.config import EXPLORE_FRAMES, EXPLORE_SOLVE_AT

    cfg = from_preset("ddpg-explore")
    mc, ll = "MountainCarContinuous-v0", "LunarLanderContinuous-v3"
    assert cfg.models == ["DDPG", "SDDPG", "PN-DDPG", "TD3", "SA-TD3"] and cfg.envs == [mc, ll] and cfg.runs == 5
    assert cfg.env_solve_at == EXPLORE_SOLVE_AT == {mc: 90.0, ll: 200.0} and cfg.solve_episodes == 100
    assert {e: cfg.for_env(e).total_frames for e in cfg.envs} == EXPLORE_FRAMES == {mc: 50_000, ll: 150_000}
    assert {e: cfg.for_env(e).solve_at for e in cfg.envs} == {e: float(gym_threshold(e)) for e in cfg.envs}
    sources = {n: src for n, _, src in preset_table("ddpg-explore")}
    says = {"models": "DDPG, SDDPG, PN-DDPG, TD3, SA-TD3", "envs": "a sparse-reward env where exploration decides",
            "env_frames": "ours (", "env_solve_at": "reward_threshold: 90 for MountainCarContinuous-v0, 200 for LunarLanderContinuous-v3",
            "solve_episodes": "'average over 100 consecutive episodes'", "ddpg_defaults": "'follows exactly as in [20]'",
            "net_arch": "Plappert et al. 2018: 64, 64"}  # fmt: skip
    for name, words in says.items():  # each setting's own source, in words that name its value
        assert words in sources[name], (name, sources[name])
    # tiny: MountainCar solves at once (a threshold nothing misses), LunarLander never; each its own budget
    tiny = from_preset("ddpg-explore", runs=1, env_frames={mc: 200, ll: 300}, env_solve_at={mc: -1e9, ll: 1e9},
                       learning_starts=100, buffer_size=1_000, batch_size=16, net_arch=[16, 16], val_every=1,
                       val_episodes=1, solve_episodes=None, test_seeds=2, test_episodes=1, max_eval_steps=30)  # fmt: skip
    out = run(tiny, tmp_path, INLINE)
    assert len(out) == 10 and all(o["status"] == "done" for o in out)
    for model in tiny.models:
        a, b = (read_json(run_dir(tmp_path, e, model, 0) / "state.json") for e in (mc, ll))
        assert (a["frames"], a["total_frames"], b["frames"], b["total_frames"]) == (200, 200, 300, 300)
        assert a["solved"]["update"] == 0 and b["solved"] is None
    rep = report(tmp_path, plots=False, reps=20)
    for model in tiny.models:
        assert f"| {mc} | {model} | -1e+09 | 0 | 1/1 |" in rep.table4
        assert f"| {ll} | {model} | 1e+09 | not solved | 0/1 |" in rep.table4
    assert f"frames per run: {mc} 200, {ll} 300" in (tmp_path / "report" / "report.md").read_text()


@pytest.mark.parametrize("overrides, message", [
    ({"env_frames": {"MountainCarContinuous-v0": 0}}, "env_frames['MountainCarContinuous-v0'] (the training budget)"),
    ({"env_frames": {"MountainCarContinuous-v0": 1.5}}, "env_frames['MountainCarContinuous-v0']"),
    ({"env_solve_at": {"MountainCarContinuous-v0": "high"}}, "env_solve_at['MountainCarContinuous-v0']"),
    ({"env_solve_at": [90]}, "env_solve_at must be a dict"),
    ({"env_solve_at": {}, "stop_when_solved": True}, "stop_when_solved needs solve_at"),
])  # fmt: skip
def test_bad_per_env_budgets_and_thresholds_name_the_setting(overrides, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        validate(from_preset("ddpg-explore", **overrides), make_envs=False)


def gym_threshold(env_id: str) -> float:
    import gymnasium as gym

    return gym.spec(env_id).reward_threshold


def out_models(out: list[dict]) -> list[str]:
    return [o["model"] for o in out]


def test_table_4_takes_the_median_over_runs_and_counts_unsolved_runs_as_never(tmp_path):
    cfg = from_preset("ddpg", **{**TINY, "runs": 3, "updates": 2, "val_every": 1}, models=["DDPG"], solve_at=-1e9)
    run(cfg, tmp_path, INLINE)
    cfg, records, _ = collect(tmp_path)
    # hand-made histories: solved at 3, at 7, never
    for rec, vals in zip(records, ([-900, -800, -700, 10, 20], [-900, -900, -900, -900, -900, -900, -900, 5], [-900, -800])):
        rec.state["history"] = [{"update": i, "val_mean": v} for i, v in enumerate(vals)]
    cfg.solve_at = 0.0
    text, rows = table4(cfg, records)
    assert rows[0]["median_iteration_solved"] == 7.0 and rows[0]["runs_solved"] == 2
    assert rows[0]["median_steps_solved"] == 7.0 * cfg.n_envs * cfg.n_steps  # iterations of n_envs x n_steps env steps
    assert f"| {7 * cfg.n_envs * cfg.n_steps:,} |" in text
    assert rows[0]["solved_iterations"] == "3;7;"
    assert rows[0]["median_best_validation"] == float(np.median([20, 5, -800]))
    records[1].state["history"][-1]["val_mean"] = -1.0  # now 2 of 3 never solve: the median is "never"
    text, rows = table4(cfg, records)
    assert rows[0]["median_iteration_solved"] == "" and "not solved" in text


def test_one_greedy_episode_at_the_threshold_is_not_solved_unless_the_mean_over_solve_episodes_is(tmp_path):
    cfg = from_preset("ddpg", **{**TINY, "runs": 2, "updates": 2, "val_every": 1}, models=["DDPG"], solve_at=-1e9)
    run(cfg, tmp_path, INLINE)
    cfg, records, _ = collect(tmp_path)
    cfg.solve_at = 300.0
    # run 0: its validation episode reaches 300 at 0 and 10, the 100-episode mean only at 20;
    # run 1 was written before solve_mean existed: its validation mean decides, at 10
    records[0].state["history"] = [{"update": 0, "val_mean": 310.0, "solve_mean": None},  # screened in, below: None
                                   {"update": 10, "val_mean": 305.0, "solve_mean": 299.9},
                                   {"update": 20, "val_mean": 320.0, "solve_mean": 300.0}]  # fmt: skip
    records[1].state["history"] = [{"update": 0, "val_mean": 250.0}, {"update": 10, "val_mean": 300.0}]
    assert [row_solves(h, 300.0) for h in records[0].history] == [False, False, True]
    _, rows = table4(cfg, records)
    assert rows[0]["solved_iterations"] == "20;10" and rows[0]["median_iteration_solved"] == 15.0
    records[0].state["history"][-1]["solve_mean"] = 299.0  # now run 0 never solves: 1 of 2 runs, the median is never
    _, rows = table4(cfg, records)
    assert rows[0]["runs_solved"] == 1 and rows[0]["median_iteration_solved"] == ""


def test_the_solve_mean_is_that_of_solve_episodes_greedy_episodes_from_the_validation_seed(tmp_path):
    few = {**TINY, "updates": 2, "val_every": 1, "solve_episodes": 3}
    cfg = from_preset("ddpg", **few, models=["DDPG"], solve_at=-1e9)
    run(cfg, tmp_path / "a", INLINE)
    history = read_json(run_dir(tmp_path / "a", "Pendulum-v1", "DDPG", 0) / "state.json")["history"]
    # the untrained model at iteration 0, rebuilt from the run's seed, plays 3 episodes from the validation seed
    again = ProtocolRun(cfg, "Pendulum-v1", "DDPG", 0, tmp_path / "again")
    model = again.new_model(again.make_train_env())
    three = play(model, again.eval_env, again.seeds.validation, 3, "map", cfg.max_eval_steps)
    assert history[0]["solve_mean"] == pytest.approx(float(np.mean(three))) and history[0]["val_mean"] == three[0]
    assert [h["solve_mean"] for h in history[1:]] == [None, None]  # solved at 0: no more 3-episode checks
    # a threshold between the first episode and the 3-episode mean: the validation passes, solving does not
    assert history[0]["val_mean"] > history[0]["solve_mean"]
    mid = (history[0]["val_mean"] + history[0]["solve_mean"]) / 2
    run(from_preset("ddpg", **{**few, "updates": 1}, models=["DDPG"], solve_at=mid), tmp_path / "b", INLINE)
    state = read_json(run_dir(tmp_path / "b", "Pendulum-v1", "DDPG", 0) / "state.json")
    assert state["history"][0]["val_mean"] >= mid > state["history"][0]["solve_mean"] and state["solved"] is None


def test_every_familys_solve_criterion_defaults_to_its_validation_mean(tmp_path):
    acer = ProtocolRun(from_preset("acer"), "saac/CarRacing-v0", "ACER", 0, tmp_path)
    scores = [880.0] * 5 + [920.0] * 5  # "the average validation score over 10 runs >= 900"
    assert acer.solve_episodes == 10 and acer.solve_mean(None, scores) == 900.0
    assert row_solves({"val_mean": 900.0, "solve_mean": acer.solve_mean(None, scores)}, 900.0)
    short = ProtocolRun(
        from_preset("ddpg", val_episodes=4, solve_episodes=None, solve_at=0.0), "Pendulum-v1", "DDPG", 0, tmp_path
    )
    assert short.solve_episodes == 4 and short.solve_mean(None, [1.0, 2.0, 3.0, -7.0]) == -0.25
    fewer = ProtocolRun(from_preset("ddpg", val_episodes=4, solve_episodes=2, solve_at=0.0), "Pendulum-v1", "DDPG", 0, tmp_path)
    assert fewer.solve_mean(None, [1.0, 2.0, 3.0, -7.0]) == 1.5  # the validation's first 2 episodes, nothing played


def test_a_folder_written_before_the_ddpg_settings_existed_resumes_with_their_defaults(tmp_path):
    cfg = from_preset("short", models=["SDDPG"], envs=["Pendulum-v1"])  # a DDPG-family folder: its settings are stored
    claim_results(cfg, tmp_path)
    saved = json.loads((tmp_path / "config.json").read_text())
    for key in ("solve_episodes", "critic_learning_rate", "ddpg_defaults"):
        del saved["identity"][key]
    (tmp_path / "config.json").write_text(json.dumps(saved))
    claim_results(cfg, tmp_path)
    loaded, _ = load_config(tmp_path)
    assert (loaded.solve_episodes, loaded.critic_learning_rate, loaded.ddpg_defaults) == (None, None, "sb3")
    with pytest.raises(ConfigMismatch, match="solve_episodes: folder has None, this call 100"):
        claim_results(from_preset("short", models=["SDDPG"], envs=["Pendulum-v1"], solve_episodes=100), tmp_path)


def test_the_ddpg_presets_models_get_lillicraps_settings_s_4_and_plapperts_critic(tmp_path):
    cfg = from_preset("ddpg", **TINY)
    models = {}
    for m in ("DDPG", "SDDPG", "PN-DDPG"):
        r = ProtocolRun(cfg, "Pendulum-v1", m, 0, tmp_path / m)
        models[m] = r.new_model(r.make_train_env())
    for name, model in models.items():
        assert (model.defaults, model.learning_rate, model.critic_learning_rate, model.tau, model.batch_size) == (
            "lillicrap", 1e-4, 1e-3, 1e-3, 32)  # fmt: skip
        assert isinstance(model.policy.critic, DDPGCritic) and model.policy.critic.q_networks[0].joint_net[0].in_features == 17
        # SDDPG keeps torch's final init: Lillicrap's U(+-3e-3) would scale its activation noise down ~20x
        assert model.policy.critic_weight_decay == 1e-2
        assert model.policy.final_layer_init == (None if name == "SDDPG" else 3e-3)
    assert models["SDDPG"].policy.actor.sa.sigma == pytest.approx(math.exp(-2.0))  # s = 4
    assert models["DDPG"].action_noise._dt == 1.0 and models["SDDPG"].action_noise is None
    assert any(isinstance(x, torch.nn.LayerNorm) for x in models["PN-DDPG"].policy.critic.modules())
    assert not any(isinstance(x, torch.nn.LayerNorm) for x in models["DDPG"].policy.critic.modules())
    # s is a setting the study sweeps: one results folder per value, from the command line
    swept, _, _ = _protocol(parser().parse_args(["run", "--preset", "ddpg", "--neg-log-var", "6"]))
    r = ProtocolRun(swept, "Pendulum-v1", "SDDPG", 0, tmp_path / "s6")
    assert swept.neg_log_var == 6.0 and r.policy_kwargs()["neg_log_var"] == 6.0


def test_presets_ddpg_shows_the_new_settings_and_their_sources(capsys):
    assert main(["presets", "ddpg"]) == 0
    out = capsys.readouterr().out
    expected = {"ddpg_defaults": "lillicrap", "learning_rate": 1e-4, "critic_learning_rate": 1e-3, "tau": 1e-3,
                "batch_size": 64, "neg_log_var": 4.0, "solve_at": 300.0, "solve_episodes": 100}  # fmt: skip
    for name, value in expected.items():
        assert PRESETS["ddpg"][name] == value
        assert f"  {name:<20} {json.dumps(value):<34} {SOURCES['ddpg'][name]}" in out
    assert "follows exactly as in [20]" in SOURCES["ddpg"]["ddpg_defaults"]
    assert "100 consecutive episodes" in SOURCES["ddpg"]["solve_episodes"]


def test_stop_when_solved_ends_training_at_the_first_solving_validation(tmp_path):
    small = {**TINY, "updates": 10, "solve_episodes": None, "learning_rate": 1e-3}  # solved: the validation's own episode
    run(from_preset("ddpg", **small, models=["PN-DDPG"], solve_at=None), tmp_path / "whole", INLINE)
    whole = read_json(run_dir(tmp_path / "whole", "Pendulum-v1", "PN-DDPG", 0) / "state.json")["history"]
    k, threshold = crossing(whole)  # where a run with this threshold solves
    cfg = from_preset("ddpg", **{**small, "updates": 40}, models=["PN-DDPG"], solve_at=threshold, stop_when_solved=True)
    run(cfg, tmp_path / "stop", INLINE)
    state = read_json(run_dir(tmp_path / "stop", "Pendulum-v1", "PN-DDPG", 0) / "state.json")
    assert state["status"] == "done" and state["solved"]["update"] == k > 0
    # the same training up to there, then no more: stopped within the iteration after the solving validation
    strip = lambda rows: [(h["update"], h["val_mean"]) for h in rows]  # noqa: E731
    assert strip(state["history"]) == strip(whole)[: strip(whole).index((k, state["solved"]["val_mean"])) + 1]
    assert state["frames"] == k * 50 and state["history"][-1]["update"] == k


@pytest.mark.parametrize(
    "overrides,message",
    [
        (dict(envs=["CartPole-v1"]), "model 'DDPG' needs a Box \\(continuous\\) action space"),
        (dict(tau=0.0), "tau must be"),
        (dict(stop_when_solved=True, solve_at=None), "stop_when_solved needs solve_at"),
        (dict(gradient_steps=0), "gradient_steps"),
        (dict(solve_episodes=0), "solve_episodes must be None or an int >= 1"),
        (dict(ddpg_defaults="paper"), "ddpg_defaults must be one of \\('sb3', 'lillicrap'\\)"),
        (dict(critic_learning_rate=-1.0), "critic_learning_rate must be a finite number > 0"),
    ],
)
def test_bad_ddpg_settings_fail_before_training(tmp_path, overrides, message):
    with pytest.raises(ValueError, match=message):
        run(from_preset("ddpg", **{**TINY, **overrides}), tmp_path / "r", INLINE)
    assert not (tmp_path / "r").exists()
