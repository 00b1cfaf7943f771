"""A killed protocol run resumes to the run it would have been where its episodes do not end
with the checkpoints: the MinAtar games (``saac.MinAtarVecEnv`` saves every game's episode, its
generator and sticky action, with the training state), an on-policy run (RecurrentA2C's SA3C:
the LSTM state, the generators, the last observations), SACER's activation noise, NN-ACER's noise
flag, the DQN family mid-anneal with a target copy between the checkpoint and the end, TD3 and
QR-DQN. The CLI's process is killed with SIGKILL after its third validation, ``run`` is called
again, and the result equals an uninterrupted run of the same settings bit for bit (weights,
optimizer moments, validation history, test scores)."""

from __future__ import annotations

import pickle

import pytest

import saac
from saac.bench.runner import read_json, run_dir
from tests.bench.test_protocol_resume import (
    ACER_ARGS,
    COMMON,
    DDPG_ARGS,
    DQN_ARGS,
    kill_after_third_validation,
    resume_and_compare,
)

BREAKOUT = "saac/MinAtar-Breakout-v0"
SMALL = ["--env", BREAKOUT, "--env-kwargs", "{}", "--max-eval-steps", "30", "--solve-episodes", "none"]
SA3C_ARGS = ["--preset", "minatar-study", *SMALL, "--n-envs", "2", "--n-steps", "5", "--updates", "40", "--val-every", "5",
             "--lstm-hidden-size", "16", "--head-dim", "16"]  # fmt: skip
ACER_MINATAR_ARGS = ["--preset", "acer-minatar", *SMALL, "--n-envs", "2", "--n-steps", "5", "--updates", "40",
                     "--val-every", "5", "--learning-starts", "20", "--buffer-size", "100", "--head-dim", "16",
                     "--model-policy-kwargs", '{"SACER": {"lstm": true, "lstm_hidden_size": 8}}']  # fmt: skip
# MinAtar's DQN settings (dqn_defaults 'minatar'): the target copied every 1000 frames, epsilon annealed over
# 100k frames; checkpoints every 700 frames, so the run is killed between the copies at 1000 and 2000 with
# epsilon mid-anneal, and the resumed run copies the target at 2000 from a checkpoint at 1400
DQN_MINATAR_ARGS = ["--preset", "dqn", *SMALL, "--trunk", "none", "--net-arch", "16", "--updates", "2400",
                    "--val-every", "700", "--learning-starts", "100", "--buffer-size", "1500", "--batch-size", "8"]  # fmt: skip
TD3_ARGS = DDPG_ARGS  # Pendulum cut at 50 steps: TD3 delays its actor updates and smooths its targets
CASES = {
    "SA3C": (SA3C_ARGS, BREAKOUT, saac.RecurrentA2C),
    "SACER": (ACER_MINATAR_ARGS, BREAKOUT, saac.ACER),
    "SA-DQN": (DQN_MINATAR_ARGS, BREAKOUT, saac.DQN),
    "NN-ACER": (ACER_ARGS, "saac/CueRecall-v0", saac.ACER),  # the CueRecall settings of the first resume test
    "TD3": (TD3_ARGS, "Pendulum-v1", saac.TD3),
    "SA-TD3": (TD3_ARGS, "Pendulum-v1", saac.TD3),
    "QRDQN": (DQN_ARGS, "saac/CueRecall-v0", saac.QRDQN),
}


@pytest.mark.parametrize("model", list(CASES))
def test_a_killed_run_resumes_exactly_with_episodes_under_way(tmp_path, model):
    args, env_id, algo = CASES[model]
    argv = [*args, *COMMON, "--models", model]
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    d = run_dir(killed, env_id, model, 0)
    kill_after_third_validation(argv, killed, d)
    before = read_json(d / "state.json")
    assert before["status"] == "training" and before["updates"] < int(args[args.index("--updates") + 1])
    with open(d / before["training_state"], "rb") as f:
        header = pickle.load(f)
    assert header["num_timesteps"] == before["frames"]
    if env_id == BREAKOUT:  # the games' own state came along, with episodes under way (Breakout's are not of fixed length)
        assert header["env_state"] is not None and header["episodes"] is None
    if model == "SA-DQN":
        assert 1000 < before["frames"] < 2000 and before["frames"] % 1000 != 0  # between two target copies, mid-anneal
    resume_and_compare(argv, killed, whole, env_id, model, algo)
