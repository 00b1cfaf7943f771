"""``saac.bench run`` for real: a local Ray with 2 CPUs, real RecurrentA2C / A2C training,
resume after the run's process is killed, locks, and the checks made before any training."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from filelock import FileLock, Timeout

import saac
from saac.bench import ConfigMismatch, RunOptions, from_preset, report, run
from saac.bench.protocol import DRIVER_LOCK
from saac.bench.runner import read_json, run_dir
from saac.eval.seeds import SeedPlan

ROOT = Path(__file__).resolve().parents[2]
TINY = dict(
    runs=2, frames=16 * 20 * 6, n_envs=16, n_steps=20, val_every=2, val_episodes=4, test_seeds=3, test_episodes=2,
    schemes=["map", "sample", "vote5"], table_scheme="vote5", variance_checkpoints=3, variance_steps=50, vote_states=2,
    lstm_hidden_size=16, head_dim=16, net_arch=[16],
)  # fmt: skip
INLINE = RunOptions(executor="inline", progress=False)


class SeedLog(gym.Env):
    """A 3-step episode env that records every seed passed to reset, per instance."""

    instances: list[SeedLog] = []
    observation_space = gym.spaces.Box(0.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self) -> None:
        self.seeds: list[int] = []
        self.t = 0
        SeedLog.instances.append(self)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.seeds.append(seed)
        self.t = 0
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.t += 1
        return np.full(2, self.t / 3, np.float32), float(action), self.t >= 3, False, {}


gym.register("saac-test/SeedLog-v0", entry_point=SeedLog)


def test_every_env_sees_only_its_own_seeds(tmp_path):
    SeedLog.instances.clear()
    cfg = from_preset("demo", **{**TINY, "runs": 1, "n_envs": 4}, models=["SA3C"], envs=["saac-test/SeedLog-v0"], env_kwargs={})
    run(cfg, tmp_path, INLINE)
    plan = SeedPlan(cfg.seed, cfg.n_envs, cfg.test_seeds)
    seen = [set(e.seeds) for e in SeedLog.instances if e.seeds]
    training = [s for s in seen if s & set(plan.training(0))]
    evaluation = [s for s in seen if not s & set(plan.training(0))]
    assert len(training) == 4 and set().union(*training) == set(plan.training(0))
    assert set().union(*evaluation) == {plan.validation, *plan.test}
    state = read_json(run_dir(tmp_path, cfg.envs[0], "SA3C", 0) / "state.json")
    assert state["validation_seed"] == plan.validation and state["test_seeds"] == plan.test


def test_runs_go_in_run_major_order_so_a_stopped_study_stays_balanced(tmp_path):
    cfg = from_preset(
        "demo", **{**TINY, "runs": 2, "n_envs": 2, "frames": 2 * 20, "val_every": 1, "test_seeds": 1, "test_episodes": 1,
                   "schemes": ["map"], "table_scheme": "map", "variance_checkpoints": 0},
        models=["A3C-LSTM", "SA3C"], envs=["saac-test/SeedLog-v0"], env_kwargs={},
    )  # fmt: skip
    summaries = run(cfg, tmp_path, INLINE)
    assert [(s["model"], s["run"]) for s in summaries] == [("A3C-LSTM", 0), ("SA3C", 0), ("A3C-LSTM", 1), ("SA3C", 1)]


def test_status_names_the_runs_done_training_and_not_started_and_the_time_left(tmp_path, capsys):
    from saac.bench.__main__ import main
    from saac.bench.protocol import claim_results, folder_status

    cfg = from_preset(
        "demo", **{**TINY, "runs": 2, "n_envs": 2, "frames": 2 * 20 * 2, "val_every": 1, "test_seeds": 1, "test_episodes": 1,
                   "schemes": ["map"], "table_scheme": "map", "variance_checkpoints": 0},
        models=["A3C-LSTM"], envs=["saac-test/SeedLog-v0"], env_kwargs={},
    )  # fmt: skip
    run(cfg, tmp_path, INLINE)
    path = run_dir(tmp_path, cfg.envs[0], "A3C-LSTM", 1) / "state.json"
    state = read_json(path)
    path.write_text(json.dumps({**state, "status": "training", "frames": 20}))  # stopped a quarter of the way
    claim_results(from_preset("demo", **{**vars(cfg), "runs": 4}), tmp_path)  # two more, not started
    st = folder_status(tmp_path, parallel=2)
    assert st.cells[cfg.envs[0], "A3C-LSTM"] == {"done": [0], "training": [1], "not started": [2, 3]}
    assert st.frames_left == 60 + 80 + 80 and st.walls == [read_json(path.parent.parent / "run0" / "state.json")["wall_s"]]
    assert (
        f"{tmp_path}: 1 of 4 run(s) done" in st.text
        and "| saac-test/SeedLog-v0 | A3C-LSTM | 1 (run 0) | 1 (run 1) | 2 (runs 2, 3) |" in st.text
    )
    assert f"about {(0.75 + 2) * st.walls[0] / 2 / 3600:.1f} h at 2 task(s) at once" in st.text
    assert main(["status", str(tmp_path)]) == 0 and "1 of 4 run(s) done" in capsys.readouterr().out
    assert main(["status", str(tmp_path / "nothing")]) == 2 and "no config.json" in capsys.readouterr().err


@pytest.mark.xdist_group("ray")  # starts a Ray instance: one at a time under pytest-xdist
def test_a_real_protocol_on_local_ray_then_report(tmp_path):
    cfg = from_preset("demo", **TINY, models=["A3C-LSTM", "SA3C", "SA-A2C"])
    summaries = run(cfg, tmp_path, RunOptions(num_cpus=2, progress=False))
    assert sorted((s["model"], s["run"]) for s in summaries) == sorted((m, r) for m in cfg.models for r in range(2))
    assert all(s["status"] == "done" for s in summaries)
    for m in cfg.models:
        for r in range(2):
            d = run_dir(tmp_path, cfg.envs[0], m, r)
            state = read_json(d / "state.json")
            assert [h["update"] for h in state["history"]] == [0, 2, 4, 6]  # every val_every updates, and the last
            assert (d / "metrics.csv").read_text().count("\n") == 1 + len(state["history"])
            assert list((d / "tb").rglob("events.out.tfevents.*"))
            expected = cfg.schemes if m != "A3C-LSTM" else ["map"]
            assert sorted(state["tests"]) == sorted(expected) and all(len(v) == 3 for v in state["tests"].values())
            lines = (d / "test_scores.csv").read_text().splitlines()
            assert lines[0] == "scheme,seed,score" and len(lines) == 1 + 3 * len(expected)
            assert {int(x.split(",")[1]) for x in lines[1:]} == set(state["test_seeds"])
            if m == "SA3C":
                assert state["probed"] == [0, 3, 6]
            algo = saac.RecurrentA2C if m != "SA-A2C" else saac.A2C
            assert sorted(f.name for f in (d / "checkpoints").glob("best_*.zip")) == [f"best_{state['best']['update']:08d}.zip"]
            best = algo.load(d / state["best"]["checkpoint"])
            assert (
                best.num_timesteps
                == state["history"][[h["update"] for h in state["history"]].index(state["best"]["update"])]["frames"]
            )
    rep = report(tmp_path)
    names = {f.name for f in rep.files}
    slug = "saac-CueRecall-v0"
    assert {f"fig2_training_{slug}.png", f"fig3_votes_{slug}_SA3C.png", f"fig4_value_variance_{slug}_SA3C.png",
            f"fig5_value_variance_last_{slug}_SA3C.png", "table2.md", "table2.csv", "table3.md", "table3.csv"} <= names  # fmt: skip
    import matplotlib.image

    assert matplotlib.image.imread(tmp_path / "report" / f"fig4_value_variance_{slug}_SA3C.png").ndim == 3
    # report.md: every table and every figure on one page, each image linked beside it
    page = (tmp_path / "report" / "report.md").read_text()
    embedded = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", page)
    assert sorted(embedded) == sorted(n for n in names if n.endswith(".png")) and "aggregate_iqm.png" in embedded
    assert all((tmp_path / "report" / n).is_file() for n in embedded)
    for md in ("table2.md", "table3.md", "aggregate.md"):
        body = (tmp_path / "report" / md).read_text().split("\n", 1)[1].rsplit("\nCode:", 1)[0].strip()
        assert body in page, md
    assert page.count("Code: ") == 1 and rep.code in page
    # the table's numbers are those of the runs' test scores
    sa = [read_json(run_dir(tmp_path, cfg.envs[0], "SA3C", r) / "state.json")["tests"]["vote5"] for r in range(2)]
    best = max(sa, key=np.mean)
    assert f"{np.mean(best):.2f} ± {np.std(best):.2f}" in rep.table2
    # a second call finds everything done and trains nothing
    again = run(cfg, tmp_path, RunOptions(num_cpus=2, progress=False))
    assert all(s.get("skipped") for s in again)


def test_the_value_variance_probe_sees_noise_only_where_activations_are_sampled(tmp_path):
    cfg = from_preset("demo", **{**TINY, "runs": 1}, models=["A3C-LSTM", "SA3C"])
    run(cfg, tmp_path, INLINE)
    d = run_dir(tmp_path, cfg.envs[0], "SA3C", 0)
    with np.load(d / "probes" / "variance_00000006.npz") as z:
        assert z["values"].shape[1] == 5 and (z["variance"] > 0).all()
        assert np.allclose(z["variance"], z["values"].var(1, ddof=1))
    with np.load(d / "probes" / "votes.npz") as z:
        assert z["votes"].shape[1] == 5 and len(z["states"]) == 2 and z["obs"].shape == (2, 7) and int(z["n_actions"]) == 6
    assert not (run_dir(tmp_path, cfg.envs[0], "A3C-LSTM", 0) / "probes").exists()


def _lock_free(path: Path) -> bool:
    lock = FileLock(str(path))
    try:
        lock.acquire(timeout=0)
    except Timeout:
        return False
    lock.release()
    return True


def _wait_for(pred, timeout: float) -> None:
    t = time.monotonic()
    while not pred():
        if time.monotonic() - t > timeout:
            raise TimeoutError
        time.sleep(0.2)


@pytest.mark.xdist_group("ray")  # starts a Ray instance: one at a time under pytest-xdist
def test_resume_after_the_run_process_is_killed(tmp_path):
    args = ["--results", str(tmp_path), "--models", "SA3C", "--runs", "1", "--frames", str(16 * 20 * 400), "--val-every", "5",
            "--lstm-hidden-size", "16", "--head-dim", "16", "--net-arch", "16", "--val-episodes", "4", "--test-seeds", "2",
            "--test-episodes", "1", "--variance-steps", "20"]  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-m", "saac.bench", "run", *args, "--num-cpus", "1", "--no-progress"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)  # fmt: skip
    d = run_dir(tmp_path, "saac/CueRecall-v0", "SA3C", 0)

    def validated(n: int) -> bool:
        try:
            return len(read_json(d / "state.json")["history"]) >= n
        except (FileNotFoundError, json.JSONDecodeError):
            return False

    try:
        _wait_for(lambda: validated(4), 180)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    # Ray's worker dies with its driver: the run's lock is free again
    _wait_for(lambda: _lock_free(d / ".lock"), 60)
    before = read_json(d / "state.json")
    assert before["status"] == "training" and before["updates"] < 400
    ckpt = d / before["checkpoint"]
    assert saac.RecurrentA2C.load(ckpt).num_timesteps == before["frames"]

    out = subprocess.run([sys.executable, "-m", "saac.bench", "run", *args, "--executor", "inline", "--no-progress"], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    after = read_json(d / "state.json")
    assert after["status"] == "done" and after["resumes"] == 1
    assert after["history"][: len(before["history"])] == before["history"]  # no finished evaluation lost
    updates = [h["update"] for h in after["history"]]
    assert updates == sorted(set(updates)) and updates[-1] == 400 and updates == list(range(0, 401, 5))
    assert after["frames"] == 16 * 20 * 400
    assert not ckpt.exists() or before["checkpoint"] == after["checkpoint"]  # the old "last" checkpoint was replaced


def test_a_run_held_by_another_call_is_left_alone(tmp_path):
    cfg = from_preset("demo", **{**TINY, "runs": 1}, models=["A3C-LSTM"])
    d = run_dir(tmp_path, cfg.envs[0], "A3C-LSTM", 0)
    d.mkdir(parents=True)
    with FileLock(str(d / ".lock")):
        out = run(cfg, tmp_path, INLINE)
    assert out[0]["status"] == "busy" and not (d / "state.json").exists()
    assert run(cfg, tmp_path, INLINE)[0]["status"] == "done"


def test_bad_input_fails_before_any_training(tmp_path):
    cases = [
        (dict(models=["A3C-LSTM", "SA4C"]), "model must be one of"),
        (dict(envs=["saac/NoSuchEnv-v0"]), "not a registered Gymnasium id"),
        (dict(frames=0), "frames (the training budget) must be an int >= 1"),
        (dict(updates=-3), "updates (the training budget) must be an int >= 1"),
        (dict(env_kwargs={"n_cue": 3}), "env_kwargs"),
        (dict(table_scheme="vote7"), "table_scheme must be one of"),
        (dict(schemes=["map", "vote"]), "inference scheme must be"),
        (dict(vote_steps=[3, -1]), "vote_steps must be"),
    ]
    for overrides, message in cases:
        with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
            run(from_preset("demo", **{**TINY, **overrides}), tmp_path / "r", INLINE)
        assert not (tmp_path / "r").exists()
    cfg = from_preset("demo", **{**TINY, "runs": 1}, models=["A3C-LSTM"])
    run(cfg, tmp_path / "r", INLINE)
    other = from_preset("demo", **{**TINY, "runs": 1, "learning_rate": 1e-4}, models=["SA3C"])
    with pytest.raises(ConfigMismatch, match="learning_rate"):
        run(other, tmp_path / "r", INLINE)
    assert not run_dir(tmp_path / "r", cfg.envs[0], "SA3C", 0).exists()
    # the command line says so and exits with 2
    out = subprocess.run([sys.executable, "-m", "saac.bench", "run", "--model", "SA4C", "--results", str(tmp_path / "c")],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 2 and "model must be one of" in out.stderr and not (tmp_path / "c").exists()


def test_the_vec_env_choice_does_not_change_results(tmp_path):
    cfg = from_preset("demo", **{**TINY, "runs": 1, "n_envs": 4}, models=["SA3C"])
    states = []
    for vec_env in ("dummy", "grouped"):
        run(cfg, tmp_path / vec_env, RunOptions(executor="inline", progress=False, vec_env=vec_env, workers=2))
        states.append(read_json(run_dir(tmp_path / vec_env, cfg.envs[0], "SA3C", 0) / "state.json"))
    strip = lambda s: [{k: v for k, v in h.items() if k != "wall_s"} for h in s["history"]]  # noqa: E731
    assert strip(states[0]) == strip(states[1]) and states[0]["tests"] == states[1]["tests"]


def test_the_paper_preset_runs_on_atari_frames(tmp_path):
    """The paper's trunk on saac/Seaquest-v0 for two updates: the same pipeline, image probes."""
    cfg = from_preset(
        "paper", models=["SA3C"], runs=1, updates=2, n_envs=2, val_every=1, test_seeds=1, schemes=["map", "vote5"],
        max_eval_steps=30, variance_checkpoints=2, variance_steps=12, vote_steps=[3, 20, 100_000],
    )  # fmt: skip
    run(cfg, tmp_path, INLINE)
    d = run_dir(tmp_path, "saac/Seaquest-v0", "SA3C", 0)
    state = read_json(d / "state.json")
    assert state["status"] == "done" and [h["update"] for h in state["history"]] == [0, 1, 2]
    with np.load(d / "probes" / "votes.npz") as z:  # the chosen steps, those within the episode
        assert z["states"].tolist() == [3, 20] and z["obs"].shape == (2, 3, 80, 80)
    rep = report(tmp_path)
    assert any(f.name == "fig3_votes_saac-Seaquest-v0_SA3C.png" for f in rep.files)


class Flaky(gym.Env):
    """2-step episodes; one step raises once ``Flaky.crash_at`` steps have run (in all instances)."""

    crash_at: int | None = None
    steps = 0
    observation_space = gym.spaces.Box(0.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(2, np.float32), {}

    def step(self, action):
        Flaky.steps += 1
        if Flaky.crash_at is not None and Flaky.steps >= Flaky.crash_at:
            Flaky.crash_at = None  # once
            raise RuntimeError("the emulator died")
        self.t += 1
        return np.ones(2, np.float32), float(action), self.t >= 2, False, {}


gym.register("saac-test/Flaky-v0", entry_point=Flaky)


def test_a_crashed_run_lets_the_others_finish_and_resumes_next_call(tmp_path):
    cfg = from_preset("demo", **{**TINY, "runs": 1, "n_envs": 2, "frames": 2 * 20 * 40, "val_every": 5, "val_episodes": 1},
                      models=["A3C-LSTM", "SA3C"], envs=["saac-test/Flaky-v0"], env_kwargs={})  # fmt: skip
    Flaky.steps, Flaky.crash_at = 0, 2 * 20 * 22  # A3C-LSTM dies after its validation at update 20
    try:
        with pytest.raises(RuntimeError, match="A3C-LSTM run 0: RuntimeError: the emulator died"):
            run(cfg, tmp_path, INLINE)
    finally:
        Flaky.crash_at = None
    crashed = read_json(run_dir(tmp_path, cfg.envs[0], "A3C-LSTM", 0) / "state.json")
    assert crashed["status"] == "training" and crashed["updates"] == 20
    assert read_json(run_dir(tmp_path, cfg.envs[0], "SA3C", 0) / "state.json")["status"] == "done"
    out = run(cfg, tmp_path, INLINE)
    resumed = read_json(run_dir(tmp_path, cfg.envs[0], "A3C-LSTM", 0) / "state.json")
    assert resumed["status"] == "done" and resumed["resumes"] == 1
    assert resumed["history"][:5] == crashed["history"] and [h["update"] for h in resumed["history"]] == list(range(0, 41, 5))
    assert {s["model"]: s.get("skipped", False) for s in out} == {"SA3C": True, "A3C-LSTM": False}


def _wait_for_lock(results: Path, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    """Until ``proc`` holds the folder's driver lock (its pid written into the lock file) and has
    written the folder's ``config.json``."""
    deadline = time.monotonic() + timeout
    lock = results / DRIVER_LOCK
    while not (lock.exists() and lock.read_text().strip() == str(proc.pid) and (results / "config.json").exists()):
        assert proc.poll() is None and time.monotonic() < deadline, "the call never held the folder's lock"
        time.sleep(0.1)


def test_a_second_call_on_a_folder_in_use_is_refused_naming_it_and_the_pid_and_a_killed_call_leaves_no_lock(tmp_path):
    args = [sys.executable, "-m", "saac.bench", "run", "--results", str(tmp_path), "--models", "A3C-LSTM", "--runs", "1",
            "--frames", str(16 * 20 * 3000), "--val-every", "5", "--lstm-hidden-size", "16", "--head-dim", "16", "--net-arch",
            "16", "--executor", "inline", "--no-progress"]  # fmt: skip
    procs = []
    try:
        first = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        procs.append(first)
        _wait_for_lock(tmp_path, first)
        config = (tmp_path / "config.json").read_bytes()
        second = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert first.poll() is None, "the first call must still be working for this to test anything"
        assert second.returncode == 1, second.stderr[-2000:]
        assert second.stderr.strip().splitlines()[-1] == (
            f"error: results folder {str(tmp_path)!r} is in use by another saac.bench run (pid {first.pid}); wait for it "
            "to end (a later call resumes and adds runs), or give another results folder"
        )
        assert "worked on" not in second.stdout and (tmp_path / "config.json").read_bytes() == config  # it touched nothing
        os.killpg(first.pid, signal.SIGKILL)  # no clean-up runs: only the OS drops the lock
        first.wait(timeout=60)
        third = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        procs.append(third)
        _wait_for_lock(tmp_path, third)  # the killed call left no stale lock
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=60)
