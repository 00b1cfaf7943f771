"""A killed off-policy protocol run resumes to the run it would have been: the CLI's process is
killed with SIGKILL after some iterations, ``run`` is called again, and the result equals an
uninterrupted run of the same settings bit for bit (weights, optimizer moments, validation
history, test scores), for the DDPG, ACER and DQN families. The episodes are of fixed length and end with the validations (Pendulum
cut at 50 steps, CueRecall's 6 steps), so every checkpoint falls at an episode start, where the
training state redraws the envs' episodes exactly (``saac.resume``)."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

import saac
from saac.bench import RunOptions, run
from saac.bench.__main__ import _protocol, parser
from saac.bench.runner import read_json, run_dir

ROOT = Path(__file__).resolve().parents[2]
INLINE = RunOptions(executor="inline", progress=False)
COMMON = ["--runs", "1", "--test-seeds", "2", "--test-episodes", "1", "--variance-checkpoints", "0", "--vote-states", "0",
          "--val-episodes", "1"]  # fmt: skip
DDPG_ARGS = ["--preset", "ddpg", "--env", "Pendulum-v1", "--env-kwargs", '{"max_episode_steps": 50}', "--updates", "16",
             "--n-steps", "25", "--val-every", "2", "--learning-starts", "50", "--gradient-steps", "10", "--buffer-size", "300",
             "--batch-size", "16", "--net-arch", "16,16", "--max-eval-steps", "50", "--solve-episodes", "none"]  # fmt: skip
ACER_ARGS = ["--preset", "acer", "--env", "saac/CueRecall-v0", "--env-kwargs", "{}", "--updates", "30", "--n-envs", "2",
             "--n-steps", "6", "--val-every", "3", "--learning-starts", "24", "--buffer-size", "120", "--net-arch", "16",
             "--head-dim", "16", "--model-policy-kwargs", '{"ACER": {"lstm": true, "lstm_hidden_size": 8}, "SACER": '
             '{"lstm": true, "lstm_hidden_size": 8}}', "--max-eval-steps", "20",
             "--solve-episodes", "none"]  # fmt: skip
DQN_ARGS = ["--preset", "dqn", "--env", "saac/CueRecall-v0", "--env-kwargs", "{}", "--trunk", "none", "--net-arch", "16",
            "--updates", "72", "--val-every", "12", "--learning-starts", "12", "--buffer-size", "40", "--batch-size", "8",
            "--max-eval-steps", "20", "--solve-episodes", "none"]  # fmt: skip
CASES = {"DDPG": (DDPG_ARGS, "Pendulum-v1"), "SDDPG": (DDPG_ARGS, "Pendulum-v1"), "PN-DDPG": (DDPG_ARGS, "Pendulum-v1"),
         "ACER": (ACER_ARGS, "saac/CueRecall-v0"), "SACER": (ACER_ARGS, "saac/CueRecall-v0"),
         "DQN": (DQN_ARGS, "saac/CueRecall-v0"), "SA-DQN": (DQN_ARGS, "saac/CueRecall-v0"),
         "NN-DQN": (DQN_ARGS, "saac/CueRecall-v0")}  # fmt: skip
ALGOS = {"ACER": saac.ACER, "SACER": saac.ACER, "DQN": saac.DQN, "SA-DQN": saac.DQN, "NN-DQN": saac.DQN}
"""The class that loads each case's checkpoints (the DDPG family's: saac.DDPG)."""


def _validations(d: Path) -> int:
    try:
        return len(read_json(d / "state.json")["history"])
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return 0


def _weights_and_moments(path: Path, algo: type) -> dict[str, torch.Tensor]:
    model = algo.load(path)
    out = {f"policy.{k}": v for k, v in model.policy.state_dict().items()}
    optimizers = [model.policy.optimizer] if hasattr(model.policy, "optimizer") else []
    optimizers += [getattr(model.policy, n).optimizer for n in ("actor", "critic") if hasattr(model.policy, n)]
    for j, opt in enumerate(optimizers):
        for i, s in opt.state_dict()["state"].items():
            out.update({f"opt{j}.{i}.{k}": torch.as_tensor(v) for k, v in s.items()})
    return out


def kill_after_third_validation(argv: list[str], results: Path, d: Path) -> None:
    """Runs the CLI on ``results`` and kills its process group with SIGKILL once the run folder
    ``d`` holds three validations (somewhere in the iterations after the third)."""
    proc = subprocess.Popen([sys.executable, "-m", "saac.bench", "run", *argv, "--results", str(results), "--executor", "inline",
                             "--no-progress"], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)  # fmt: skip
    try:
        t0 = time.monotonic()
        while _validations(d) < 3:
            assert proc.poll() is None, proc.stderr.read().decode()[-3000:] if proc.stderr else proc.returncode
            assert time.monotonic() - t0 < 240, "the run never reached its third validation"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def resume_and_compare(argv: list[str], killed: Path, whole: Path, env_id: str, model: str, algo: type) -> dict:
    """Resumes the killed run in ``killed``, trains the same settings uninterrupted in ``whole``,
    and asserts the two equal (status, history, tests, best update, weights and optimizer
    moments bit for bit); returns the resumed run's state."""
    d = run_dir(killed, env_id, model, 0)
    cfg, _, _ = _protocol(parser().parse_args(["run", *argv]))
    run(cfg, killed, INLINE)  # resumes
    run(cfg, whole, INLINE)  # the same settings, never interrupted
    after, reference = read_json(d / "state.json"), read_json(run_dir(whole, env_id, model, 0) / "state.json")
    assert after["status"] == reference["status"] == "done" and after["resumes"] == 1 and reference["resumes"] == 0
    strip = [{k: v for k, v in h.items() if k != "wall_s"} for h in after["history"]]
    assert strip == [{k: v for k, v in h.items() if k != "wall_s"} for h in reference["history"]]
    assert after["tests"] == reference["tests"] and after["best"]["update"] == reference["best"]["update"]
    got = _weights_and_moments(d / after["checkpoint"], algo)
    want = _weights_and_moments(run_dir(whole, env_id, model, 0) / reference["checkpoint"], algo)
    assert sorted(got) == sorted(want) and any(k.startswith("opt") for k in want)
    unequal = [k for k in want if not torch.equal(got[k], want[k])]
    assert not unequal, unequal
    return after


@pytest.mark.parametrize("model", list(CASES))
def test_a_killed_off_policy_run_resumes_to_the_uninterrupted_run_bit_for_bit(tmp_path, model):
    args, env_id = CASES[model]
    argv = [*args, *COMMON, "--models", model]
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    d = run_dir(killed, env_id, model, 0)
    kill_after_third_validation(argv, killed, d)
    before = read_json(d / "state.json")
    assert before["status"] == "training" and 4 <= before["updates"] < int(args[args.index("--updates") + 1])
    # the replay buffer was saved with the last checkpoint, full of what the run had collected
    with open(d / before["training_state"], "rb") as f:
        header = pickle.load(f)
        buffer = pickle.load(f)
    assert header["num_timesteps"] == before["frames"]
    if model.endswith("ACER"):  # whole segments of 2 x 6; the one the next rollout writes is not complete
        assert buffer.n_transitions == min(before["frames"], 120 - 12)
    else:
        assert buffer.size() == min(before["frames"], int(args[args.index("--buffer-size") + 1]))
    after = resume_and_compare(argv, killed, whole, env_id, model, ALGOS.get(model, saac.DDPG))
    assert "training_state" not in after and not list((d / "checkpoints").glob("*.train.pkl"))  # training done: no buffer kept
