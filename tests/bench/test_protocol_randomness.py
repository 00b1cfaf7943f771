"""A protocol run is the same run whatever it measures along the way and whatever its budget: the
variance probes (Fig. 4-5), the validations and the tests draw from generators of their own
(``saac.randomness.forked_randomness``), so a run with variance checkpoints trains as one without,
and a run of budget 3B trains as one of budget B up to B, bit for bit. Each family whose runs are
probed: the DQN family (SA-DQN), the A3C family (SA3C on ``saac.RecurrentA2C``), the feed-forward
actor-critics (SA-A2C) and the ACER family (SACER), each on MinAtar Breakout with the protocol's
own runner."""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

import saac
from saac.bench import RunOptions, from_preset, run
from saac.bench.runner import read_json, run_dir
from saac.randomness import forked_randomness
from tests.fingerprints.fingerprint import checkpoint_tensors, digest

INLINE = RunOptions(executor="inline", progress=False)
ENV = "saac/MinAtar-Breakout-v0"
_SMALL = dict(envs=[ENV], runs=1, vote_states=0, variance_steps=20, max_eval_steps=40, val_episodes=1, test_seeds=1,
              test_episodes=1, schemes=["map", "sample"], table_scheme="map")  # fmt: skip
FAMILIES: dict[str, tuple[str, dict[str, Any], int]] = {
    # model: (preset, its tiny settings, the budget B in updates)
    "SA-DQN": ("dqn", dict(learning_starts=50, buffer_size=1_000, val_every=50, **_SMALL), 150),
    "SA3C": ("minatar-study", dict(n_envs=4, n_steps=5, lstm_hidden_size=16, head_dim=16, val_every=10, **_SMALL), 30),
    "SA-A2C": ("minatar-study", dict(n_envs=4, n_steps=5, net_arch=[16], head_dim=16, val_every=10, **_SMALL), 30),
    # a constant learning rate: the linear decay spans the budget, which then is part of the run by design
    "SACER": ("acer-minatar-t5", dict(n_envs=4, n_steps=5, learning_starts=100, buffer_size=500, lstm_hidden_size=16,
                                      head_dim=16, val_every=10, lr_schedule="constant", **_SMALL), 30),
}  # fmt: skip


def _train(model: str, directory: Path, updates: int, checkpoints: int) -> Path:
    preset, settings, _ = FAMILIES[model]
    cfg = from_preset(preset, models=[model], updates=updates, variance_checkpoints=checkpoints, **settings)
    out = run(cfg, directory, INLINE)
    assert [o["status"] for o in out] == ["done"]
    return run_dir(directory, ENV, model, 0)


def _history(state: dict[str, Any], up_to: int | None = None) -> list[dict[str, Any]]:
    return [
        {k: v for k, v in row.items() if k != "wall_s"} for row in state["history"] if up_to is None or row["update"] <= up_to
    ]


def _tensors(path: Path) -> str:
    """The hash of a checkpoint's networks and optimizer states."""
    return digest(checkpoint_tensors(path))


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    yield


@pytest.mark.parametrize("model", list(FAMILIES))
def test_a_run_with_variance_probes_trains_as_one_without(model, tmp_path):
    updates = FAMILIES[model][2]
    probed = _train(model, tmp_path / "probed", updates, checkpoints=3)
    plain = _train(model, tmp_path / "plain", updates, checkpoints=0)
    a, b = read_json(probed / "state.json"), read_json(plain / "state.json")
    assert a["probed"] == [0, updates // 2, updates] and b["probed"] == []
    assert _tensors(probed / a["checkpoint"]) == _tensors(plain / b["checkpoint"])  # the same parameters, bit for bit
    assert _history(a) == _history(b) and a["best"]["update"] == b["best"]["update"]
    assert a["tests"] == b["tests"]  # the sampled scheme's draws too: the last probe left torch's generator alone


@pytest.mark.parametrize("model", list(FAMILIES))
def test_a_run_of_three_times_the_budget_is_the_same_run_up_to_the_shorter_budget(model, tmp_path):
    budget = FAMILIES[model][2]
    # 4 variance checkpoints each: the short run probes at 0, B/3, 2B/3, B, the long one at 0, B, 2B, 3B
    short = _train(model, tmp_path / "short", budget, checkpoints=4)
    long = _train(model, tmp_path / "long", 3 * budget, checkpoints=4)
    a, b = read_json(short / "state.json"), read_json(long / "state.json")
    assert a["probed"] == [0, budget // 3, 2 * budget // 3, budget] and b["probed"] == [0, budget, 2 * budget, 3 * budget]
    assert _history(a) == _history(b, up_to=budget) and len(_history(b)) > len(_history(a))
    # the long run's model at update B (saved at its probe there) is the short run's last model
    assert _tensors(short / a["checkpoint"]) == _tensors(long / "checkpoints" / f"update_{budget:08d}.zip")


def test_forked_randomness_leaves_every_generator_and_the_noise_as_they_were():
    model = saac.DQN("NN-DQN", saac.MinAtarVecEnv(ENV, 1, seed=0), learning_starts=10, buffer_size=100, seed=3)
    model.replay_rng = np.random.default_rng(5)  # a generator the model keeps: found among its attributes
    policy = model.policy
    policy.set_training_mode(True)

    def draws() -> tuple[Any, ...]:
        return (random.random(), float(np.random.rand()), float(torch.rand(())), int(model.action_space.sample()),
                float(model.replay_rng.random()))  # fmt: skip

    noise = {k: v.clone() for k, v in policy.state_dict().items()}
    modes = [m.training for m in policy.modules()]  # the target network stays in eval mode
    with forked_randomness(model):
        inside = [draws() for _ in range(3)]
        policy.set_training_mode(False)
        policy.q_net.reset_noise()  # and a new draw of the noise
    assert [draws() for _ in range(3)] == inside  # the same numbers again: each generator is where it was
    assert policy.training and [m.training for m in policy.modules()] == modes
    after = policy.state_dict()
    assert all(torch.equal(noise[k], after[k]) for k in noise)


def test_a_test_phase_resumed_in_a_new_process_scores_as_the_uninterrupted_one(tmp_path):
    """Each test cell (scheme, test seed) seeds its own draws: a run whose process ended during
    its tests (emulated: the last scheme's scores removed and the status set back to testing,
    as a kill leaves it) scores the same after the resume, in a fresh process, though the
    schemes before it drew from the generators in the uninterrupted run."""
    import json
    import subprocess
    import sys

    preset, settings, budget = FAMILIES["SA-DQN"]
    # s = 0 (sigma 1): the sampled schemes' actions, and so their scores, depend on the draws
    settings = {**settings, "schemes": ["map", "vote5", "sample"], "test_seeds": 3, "test_episodes": 2, "neg_log_var": 0.0,
                "max_eval_steps": 200}  # fmt: skip
    cfg = from_preset(preset, models=["SA-DQN"], updates=budget, variance_checkpoints=0, **settings)
    assert [o["status"] for o in run(cfg, tmp_path, INLINE)] == ["done"]
    d = run_dir(tmp_path, ENV, "SA-DQN", 0)
    whole = read_json(d / "state.json")
    # killed after the vote, before the one-sample scheme: its draws must not depend on the vote's
    state = {**whole, "status": "testing", "tests": {k: whole["tests"][k] for k in ("map", "vote5")}}
    (d / "state.json").write_text(json.dumps(state))
    script = (
        "import torch, numpy, sys\nfrom saac.bench import RunOptions, run\nfrom saac.bench.protocol import load_config\n"
        "torch.manual_seed(12345); torch.rand(7); numpy.random.seed(3)\n"  # other generator states than the first process's
        f"cfg, _ = load_config({str(tmp_path)!r})\nrun(cfg, {str(tmp_path)!r}, RunOptions(executor='inline', progress=False))\n"
    )
    subprocess.run([sys.executable, "-c", script], check=True, capture_output=True)
    resumed = read_json(d / "state.json")
    assert resumed["status"] == "done" and resumed["tests"] == whole["tests"]
