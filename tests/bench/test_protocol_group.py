"""``saac.bench run --group R``: the runs of one (env, model) trained together in one process as
one batched network (``saac.group``) on a real MinAtar game, each run's folder what the run
writes alone (to float rounding); a group killed with SIGKILL, or failing part way through a
validation, resumes and finishes every run; a model that cannot group trains one run per task;
bad values of ``group`` are refused."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest
import torch
from filelock import FileLock

import saac
from saac.bench import RunOptions, from_preset, run
from saac.bench.__main__ import main, parser
from saac.bench.protocol import _tasks, folder_status
from saac.bench.runner import ProtocolRun, read_json, run_dir
from tests.bench.test_protocol_resume import kill_after_third_validation
from tests.bench.test_protocol_resume_exact import BREAKOUT

INLINE = RunOptions(executor="inline", progress=False)
TINY = dict(envs=[BREAKOUT], models=["SA-DQN"], runs=3, frames=450, val_every=150, learning_starts=100, buffer_size=500,
            net_arch=[32], val_episodes=2, test_seeds=2, test_episodes=1, max_eval_steps=60, variance_checkpoints=0,
            vote_states=0)  # fmt: skip
"""The ``dqn`` preset shrunk: 450 updates of one frame each, validated every 150."""
ARGV = ["--preset", "dqn", "--env", BREAKOUT, "--env-kwargs", "{}", "--models", "SA-DQN", "--runs", "3", "--frames", "450",
        "--val-every", "150", "--learning-starts", "100", "--buffer-size", "500", "--net-arch", "32", "--val-episodes", "2",
        "--test-seeds", "2", "--test-episodes", "1", "--max-eval-steps", "60", "--variance-checkpoints", "0",
        "--vote-states", "0"]  # fmt: skip
"""``TINY`` on the command line."""
UPDATES = [0, 150, 300, 450]
ROUNDING = dict(rtol=1e-4, atol=1e-5)
"""How far a grouped run's weights and optimizer moments may be from the run trained alone: a
batched product sums in another order than one run's (float32 rounding, about 1e-7 after these
updates); a run given another run's batch, noise or update is off by orders of magnitude more."""
SCORE_SLACK = 1.0
"""How far a grouped run's validation means may be from the run trained alone: the greedy
actions agree unless a rounding difference flips a near tie, which moves a Breakout episode's
score by a point or so (at these budgets they agree exactly)."""


def _states(results: Path, runs: int = 3) -> list[dict]:
    return [read_json(run_dir(results, BREAKOUT, "SA-DQN", r) / "state.json") for r in range(runs)]


def _strip(history: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in history]


def _tensors(results: Path, r: int, checkpoint: str) -> dict[str, torch.Tensor]:
    model = saac.DQN.load(run_dir(results, BREAKOUT, "SA-DQN", r) / checkpoint)
    out = {f"policy.{k}": v for k, v in model.policy.state_dict().items()}
    for i, s in model.policy.optimizer.state_dict()["state"].items():
        out.update({f"opt.{i}.{k}": torch.as_tensor(v) for k, v in s.items()})
    return out


def assert_close_tensors(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor], what: str) -> None:
    assert sorted(a) == sorted(b), what
    for k in a:
        torch.testing.assert_close(a[k], b[k], **ROUNDING, msg=lambda m, k=k: f"{what} {k}: {m}")


def assert_as_alone(grouped: Path, alone: Path, runs: int = 3, probed: tuple[int, ...] = ()) -> None:
    """Every run of ``grouped`` finished as the same run of ``alone``: the same validations and
    checkpoints, validation means within ``SCORE_SLACK``, weights and optimizer moments within
    ``ROUNDING`` (of the last checkpoint and of those at the ``probed`` updates, whose value
    samples too)."""
    for r, (got, want) in enumerate(zip(_states(grouped, runs), _states(alone, runs), strict=True)):
        assert got["status"] == want["status"] == "done", r
        assert [h["update"] for h in got["history"]] == [h["update"] for h in want["history"]] == UPDATES
        assert [h["frames"] for h in got["history"]] == [h["frames"] for h in want["history"]]
        for g, w in zip(got["history"], want["history"], strict=True):
            assert g["val_mean"] == pytest.approx(w["val_mean"], abs=SCORE_SLACK), (r, g, w)
        assert sorted(got["tests"]) == sorted(want["tests"]) == ["map", "sample", "vote5"]
        assert got["checkpoint"] == want["checkpoint"] and "training_state" not in got
        last = _tensors(grouped, r, got["checkpoint"])
        assert any(k.startswith("opt.") for k in last)
        assert_close_tensors(last, _tensors(alone, r, want["checkpoint"]), f"run {r}")
        assert got["probed"] == want["probed"] and set(probed) <= set(got["probed"])
        for u in probed:  # a checkpoint and value samples between validations
            name = f"update_{u:08d}"
            assert_close_tensors(_tensors(grouped, r, f"checkpoints/{name}.zip"), _tensors(alone, r, f"checkpoints/{name}.zip"),
                                 f"run {r} at update {u}")  # fmt: skip
            values = [np.load(run_dir(d, BREAKOUT, "SA-DQN", r) / "probes" / f"variance_{u:08d}.npz")["values"]
                      for d in (grouped, alone)]  # fmt: skip
            np.testing.assert_allclose(values[0], values[1], **ROUNDING)


def test_group_1_is_the_default_path_byte_for_byte(tmp_path):
    cfg = from_preset("dqn", **{**TINY, "runs": 2, "frames": 300})
    run(cfg, tmp_path / "default", INLINE)
    run(cfg, tmp_path / "one", RunOptions(executor="inline", progress=False, group=1))
    for r in range(2):
        a, b = (run_dir(tmp_path / name, BREAKOUT, "SA-DQN", r) for name in ("default", "one"))
        sa, sb = read_json(a / "state.json"), read_json(b / "state.json")
        assert _strip(sa["history"]) == _strip(sb["history"]) and sa["tests"] == sb["tests"]
        assert (a / "test_scores.csv").read_bytes() == (b / "test_scores.csv").read_bytes()
        assert sa["checkpoint"] == sb["checkpoint"] and sa["best"]["update"] == sb["best"]["update"]
        metrics = [list(csv.DictReader(io.StringIO((d / "metrics.csv").read_text()))) for d in (a, b)]
        assert [{k: v for k, v in row.items() if k != "wall_s"} for row in metrics[0]] == [
            {k: v for k, v in row.items() if k != "wall_s"} for row in metrics[1]
        ]


def test_a_group_of_three_sa_dqn_runs_finishes_each_run_as_alone(tmp_path):
    cfg = from_preset("dqn", **{**TINY, "variance_checkpoints": 3, "variance_steps": 20})  # probed at 0, 225 and 450
    out = run(cfg, tmp_path / "grouped", RunOptions(executor="inline", progress=False, group=3))
    assert [(o["run"], o["status"]) for o in out] == [(0, "done"), (1, "done"), (2, "done")]
    for r in range(3):  # each run keeps its own folder
        d = run_dir(tmp_path / "grouped", BREAKOUT, "SA-DQN", r)
        assert {"state.json", "metrics.csv", "test_scores.csv", "progress.json"} <= {p.name for p in d.iterdir()}
        assert (d / "test_scores.csv").read_text().startswith("scheme,seed,score\n")
        assert not list((d / "checkpoints").glob("*.train.pkl")) and list((d / "tb").iterdir())
    states = _states(tmp_path / "grouped")
    assert [s["group"] for s in states] == [[0, 1, 2]] * 3  # the runs trained together
    assert folder_status(tmp_path / "grouped").walls == [s["wall_s"] / 3 for s in states]  # a third of the group's time each
    run(cfg, tmp_path / "alone", INLINE)
    assert_as_alone(tmp_path / "grouped", tmp_path / "alone", probed=(0, 225, 450))
    assert not any("group" in s for s in _states(tmp_path / "alone"))
    assert len({read_json(run_dir(tmp_path / "grouped", BREAKOUT, "SA-DQN", r) / "state.json")["train_seeds"][0]
                for r in range(3)}) == 3  # fmt: skip


def test_a_group_killed_with_sigkill_resumes_and_finishes_every_run(tmp_path):
    killed = tmp_path / "killed"
    kill_after_third_validation([*ARGV, "--group", "3"], killed, run_dir(killed, BREAKOUT, "SA-DQN", 0))
    before = _states(killed)  # typically [300, 150, 150]: killed between the runs' checkpoints at update 300
    assert before[0]["status"] == "training" and before[0]["updates"] == 300
    assert all(s["updates"] in (150, 300) for s in before)
    out = run(from_preset("dqn", **TINY), killed, RunOptions(executor="inline", progress=False, group=3))
    assert [o["status"] for o in out] == ["done"] * 3
    for state in _states(killed):
        assert state["status"] == "done" and state["resumes"] == 1 and [h["update"] for h in state["history"]] == UPDATES
        assert sorted(state["tests"]) == ["map", "sample", "vote5"]


def test_runs_behind_catch_up_alone_and_the_group_finishes_as_alone(tmp_path, monkeypatch):
    # run 1 fails at its third validation (update 300): run 0 has saved its checkpoint there, runs 1 and 2 are at 150
    cfg, opts = from_preset("dqn", **TINY), RunOptions(executor="inline", progress=False, group=3)
    validate = ProtocolRun.validate

    def failing(self, model, updates):
        if self.run == 1 and updates == 300:
            raise RuntimeError("the machine went away")
        validate(self, model, updates)

    monkeypatch.setattr(ProtocolRun, "validate", failing)
    with pytest.raises(RuntimeError, match="runs failed") as failed:
        run(cfg, tmp_path / "resumed", opts)
    assert all(f"SA-DQN run {r}: RuntimeError: the machine went away" in str(failed.value) for r in range(3))
    assert [s["updates"] for s in _states(tmp_path / "resumed")] == [300, 150, 150]
    monkeypatch.setattr(ProtocolRun, "validate", validate)
    out = run(cfg, tmp_path / "resumed", opts)  # runs 1 and 2 train alone from 150 to 300, then the three together
    assert [o["status"] for o in out] == ["done"] * 3 and all(s["resumes"] == 1 for s in _states(tmp_path / "resumed"))
    run(cfg, tmp_path / "alone", INLINE)
    assert_as_alone(tmp_path / "resumed", tmp_path / "alone")


def test_a_run_another_call_holds_is_left_out_of_the_group(tmp_path):
    cfg = from_preset("dqn", **{**TINY, "frames": 150})
    d = run_dir(tmp_path, BREAKOUT, "SA-DQN", 1)
    d.mkdir(parents=True)
    with FileLock(str(d / ".lock")):
        out = run(cfg, tmp_path, RunOptions(executor="inline", progress=False, group=3))
    assert [(o["run"], o["status"]) for o in out] == [(0, "done"), (1, "busy"), (2, "done")]
    assert not (d / "state.json").exists()
    assert [o["status"] for o in run(cfg, tmp_path, RunOptions(executor="inline", progress=False, group=3))] == [
        "done", "done", "done"]  # fmt: skip


def test_a_model_that_cannot_group_trains_one_run_per_task_and_says_so(tmp_path, capsys):
    argv = ["run", "--models", "A2C", "--runs", "2", "--n-envs", "2", "--updates", "2", "--val-every", "1",
            "--val-episodes", "1", "--test-seeds", "1", "--test-episodes", "1", "--variance-checkpoints", "0",
            "--vote-states", "0", "--max-eval-steps", "20", "--schemes", "map", "--table-scheme", "map", "--executor",
            "inline", "--no-progress", "--group", "2", "--results", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    printed = capsys.readouterr().out
    assert printed.count("cannot train in a group") == 1 and "A2C: cannot train in a group" in printed
    assert [read_json(run_dir(tmp_path, "saac/CueRecall-v0", "A2C", r) / "state.json")["status"] for r in range(2)] == [
        "done",
        "done",
    ]


def test_the_todo_runs_go_in_groups_of_up_to_r_runs_per_env_and_model_in_run_order(capsys):
    todo = [(e, m, r, Path(f"{e}{m}{r}")) for r in (1, 2, 3, 4, 5) for e in ("a", "b") for m in ("SA-DQN", "SDDPG")]
    tasks = _tasks(todo, 2)
    assert sorted(todo) == sorted(t for task in tasks for t in task)
    groups = [[(e, m, r) for e, m, r, _ in task] for task in tasks]
    assert groups[:6] == [[("a", "SA-DQN", 1), ("a", "SA-DQN", 2)], [("a", "SDDPG", 1)],
                          [("b", "SA-DQN", 1), ("b", "SA-DQN", 2)], [("b", "SDDPG", 1)], [("a", "SDDPG", 2)],
                          [("b", "SDDPG", 2)]]  # fmt: skip
    assert [("a", "SA-DQN", 5)] in groups and [("b", "SA-DQN", 3), ("b", "SA-DQN", 4)] in groups
    assert all(len(task) == 1 for task in tasks if task[0][1] == "SDDPG")  # cannot group: one run per task
    assert [task[0][2] for task in tasks] == sorted(task[0][2] for task in tasks)  # run-major still
    assert capsys.readouterr().out.count("SDDPG: cannot train in a group") == 1
    assert _tasks(todo, 1) == [[t] for t in todo]


@pytest.mark.parametrize("value", [0, -2, 1.5, True, "2", None])
def test_bad_group_values_are_refused_naming_the_setting(tmp_path, value):
    with pytest.raises(ValueError, match=r"group \(runs trained together\) must be an int >= 1, got "):
        run(from_preset("dqn", **TINY), tmp_path, RunOptions(executor="inline", progress=False, group=value))
    assert not (tmp_path / "config.json").exists()  # refused before the folder is claimed


def test_the_cli_shows_group_among_the_execution_options_and_refuses_bad_values(tmp_path, capsys):
    with pytest.raises(SystemExit):
        parser().parse_args(["run", "--help"])
    text = capsys.readouterr().out
    assert "--group GROUP" in text.split("execution:", 1)[1]
    assert main(["run", *ARGV, "--group", "0", "--results", str(tmp_path / "r")]) == 2
    assert capsys.readouterr().err.strip().endswith("error: group (runs trained together) must be an int >= 1, got 0")
    with pytest.raises(SystemExit) as exit_:
        main(["run", *ARGV, "--group", "two", "--results", str(tmp_path / "r")])
    assert exit_.value.code == 2 and "argument --group: invalid int value: 'two'" in capsys.readouterr().err


def test_qrdqn_runs_train_in_a_group_too(tmp_path):
    cfg = from_preset(
        "dqn",
        **{**TINY, "models": ["SA-QRDQN"], "runs": 2, "frames": 300, "model_policy_kwargs": {"SA-QRDQN": {"n_quantiles": 8}}},
    )
    out = run(cfg, tmp_path, RunOptions(executor="inline", progress=False, group=2))
    assert [(o["run"], o["status"]) for o in out] == [(0, "done"), (1, "done")]
    states = [read_json(run_dir(tmp_path, BREAKOUT, "SA-QRDQN", r) / "state.json") for r in range(2)]
    assert [s["group"] for s in states] == [[0, 1], [0, 1]] and all(s["tests"] for s in states)
