"""The protocol on the ACER family (Table 4's right half): real saac.ACER training in the
protocol, early stop once solved, the probes of SACER's sampled activations, and the checks before
training."""

from __future__ import annotations

import pytest

from saac.bench import RunOptions, from_preset, report, run
from saac.bench.config import validate
from saac.bench.runner import read_json, run_dir

INLINE = RunOptions(executor="inline", progress=False)
TINY = dict(envs=["CartPole-v1"], runs=1, updates=6, n_envs=2, n_steps=10, learning_starts=20, buffer_size=400,
            val_every=2, val_episodes=1, net_arch=[16], head_dim=16, test_seeds=2, max_eval_steps=50)  # fmt: skip


def test_the_acer_family_runs_the_protocol_and_reports_table_4(tmp_path):
    cfg = from_preset("acer", **TINY, solve_at=-1e9, stop_when_solved=False, variance_checkpoints=2, variance_steps=20,
                      vote_states=2)  # fmt: skip
    out = run(cfg, tmp_path, INLINE)
    assert sorted(o["model"] for o in out) == ["ACER", "NN-ACER", "SACER"] and all(o["status"] == "done" for o in out)
    for model in ("ACER", "SACER", "NN-ACER"):
        d = run_dir(tmp_path, "CartPole-v1", model, 0)
        state = read_json(d / "state.json")
        assert [h["update"] for h in state["history"]] == [0, 2, 4, 6] and state["frames"] == 6 * 2 * 10
        assert sorted(state["tests"]) == (["map", "sample", "vote5"] if model == "SACER" else ["map"])
        assert (d / "probes" / "votes.npz").exists() == (model == "SACER")
    rep = report(tmp_path, plots=True, reps=50)
    for model in ("ACER", "SACER", "NN-ACER"):
        assert f"| CartPole-v1 | {model} | 0 | 1/1 |" in rep.table4
    assert any(f.name == "fig2_training_CartPole-v1.png" for f in rep.files)


def test_stop_when_solved_ends_an_acer_run_at_its_first_solving_validation(tmp_path):
    cfg = from_preset("acer", **{**TINY, "updates": 40}, models=["SACER"], solve_at=-1e9)
    run(cfg, tmp_path, INLINE)
    state = read_json(run_dir(tmp_path, "CartPole-v1", "SACER", 0) / "state.json")
    assert state["status"] == "done" and state["solved"]["update"] == 0 and state["frames"] <= 2 * 2 * 10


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
