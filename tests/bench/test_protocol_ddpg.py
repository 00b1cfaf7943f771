"""The protocol on the DDPG family (Table 4's left half): real saac.DDPG training on Pendulum,
the median iteration of solving, early stop once solved, and the checks before training."""

from __future__ import annotations

import numpy as np
import pytest

from saac.bench import RunOptions, from_preset, report, run
from saac.bench.report import collect, table4
from saac.bench.runner import read_json, run_dir

INLINE = RunOptions(executor="inline", progress=False)
TINY = dict(envs=["Pendulum-v1"], runs=1, updates=6, n_steps=50, learning_starts=100, val_every=2, net_arch=[16, 16],
            buffer_size=2_000, batch_size=32, test_seeds=2, max_eval_steps=50)  # fmt: skip


def test_the_ddpg_family_runs_the_protocol_and_reports_table_4(tmp_path):
    # a threshold every validation passes: solved at the first one (iteration 0) for every run
    cfg = from_preset("ddpg", **TINY, solve_at=-1e9)
    out = run(cfg, tmp_path, INLINE)
    assert sorted(o["model"] for o in out) == ["DDPG", "PN-DDPG", "SDDPG"] and all(o["status"] == "done" for o in out)
    for model in ("DDPG", "SDDPG", "PN-DDPG"):
        state = read_json(run_dir(tmp_path, "Pendulum-v1", model, 0) / "state.json")
        assert [h["update"] for h in state["history"]] == [0, 2, 4, 6]
        assert state["frames"] == 6 * 50 and state["solved"]["update"] == 0
        # SDDPG is tested under every scheme, the deterministic actors under MAP only
        assert sorted(state["tests"]) == (["map", "sample", "vote5"] if model == "SDDPG" else ["map"])
        assert len(state["tests"]["map"]) == 2
    rep = report(tmp_path, plots=True)
    assert "| Pendulum-v1 | SDDPG | 0 | 1/1 |" in rep.table4
    assert (tmp_path / "report" / "table4.csv").exists() and (tmp_path / "report" / "fig2_training_Pendulum-v1.png").exists()


def test_table_4_takes_the_median_over_runs_and_counts_unsolved_runs_as_never(tmp_path):
    cfg = from_preset("ddpg", **{**TINY, "runs": 3, "updates": 2, "val_every": 1}, models=["DDPG"], solve_at=-1e9)
    run(cfg, tmp_path, INLINE)
    cfg, records = collect(tmp_path)
    # hand-made histories: solved at 3, at 7, never
    for rec, vals in zip(records, ([-900, -800, -700, 10, 20], [-900, -900, -900, -900, -900, -900, -900, 5], [-900, -800])):
        rec.state["history"] = [{"update": i, "val_mean": v} for i, v in enumerate(vals)]
    cfg.solve_at = 0.0
    text, rows = table4(cfg, records)
    assert rows[0]["median_iteration_solved"] == 7.0 and rows[0]["runs_solved"] == 2
    assert rows[0]["solved_iterations"] == "3;7;"
    assert rows[0]["median_best_validation"] == float(np.median([20, 5, -800]))
    records[1].state["history"][-1]["val_mean"] = -1.0  # now 2 of 3 never solve: the median is "never"
    text, rows = table4(cfg, records)
    assert rows[0]["median_iteration_solved"] == "" and "not solved" in text


def test_stop_when_solved_ends_training_at_the_first_solving_validation(tmp_path):
    cfg = from_preset("ddpg", **{**TINY, "updates": 40}, models=["PN-DDPG"], solve_at=-1e9, stop_when_solved=True)
    run(cfg, tmp_path, INLINE)
    state = read_json(run_dir(tmp_path, "Pendulum-v1", "PN-DDPG", 0) / "state.json")
    assert state["status"] == "done" and state["solved"]["update"] == 0
    assert state["frames"] <= 2 * 50  # stopped within the iteration after the solving validation, not at 40 x 50


@pytest.mark.parametrize(
    "overrides,message",
    [
        (dict(envs=["CartPole-v1"]), "model 'DDPG' needs a Box \\(continuous\\) action space"),
        (dict(tau=0.0), "tau must be"),
        (dict(stop_when_solved=True, solve_at=None), "stop_when_solved needs solve_at"),
        (dict(gradient_steps=0), "gradient_steps"),
    ],
)
def test_bad_ddpg_settings_fail_before_training(tmp_path, overrides, message):
    with pytest.raises(ValueError, match=message):
        run(from_preset("ddpg", **{**TINY, **overrides}), tmp_path / "r", INLINE)
    assert not (tmp_path / "r").exists()
