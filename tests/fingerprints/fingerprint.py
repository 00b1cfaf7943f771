"""Fingerprints of what every model computes: for each model ``python -m saac.bench models``
lists, a tiny fixed-seed protocol run (``saac.bench.run`` inline, one run, a few hundred
updates on a small env of its family) and the SHA-256 of its last checkpoint's tensors (the
parameters and buffers of every network and every optimizer's state, read straight from the
SB3 zip), of its validation history (``wall_s`` left out) and of its test scores.

``python tests/fingerprints/record.py`` writes them to ``fingerprints.json``;
``tests/fingerprints/test_fingerprints.py`` recomputes them and wants the same hashes, bit for
bit. A change that must move a fingerprint records them anew and says in its commit which and why.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
RECORDED = HERE / "fingerprints.json"

_ATARI_LIKE = dict(max_eval_steps=40, test_seeds=1, test_episodes=1, val_episodes=1)
FAMILIES: dict[str, dict[str, Any]] = {
    # the recurrent A3C-LSTM family and the feed-forward actor-critics, on MinAtar with MinAtar's trunk
    "a3c": dict(
        preset="minatar-study",
        models=["A3C-LSTM", "SA3C", "FSA3C", "HPA3C", "NN-A3C", "Dropout-A3C"],
        overrides=dict(n_envs=4, n_steps=5, frames=4 * 5 * 30, lstm_hidden_size=16, head_dim=16, val_every=10,
                       variance_checkpoints=2, variance_steps=20, vote_states=2, **_ATARI_LIKE),
    ),
    "a2c": dict(
        preset="minatar-study",
        models=["A2C", "SA-A2C", "FSA-A2C", "HP-A2C", "NN-A2C", "Dropout-A2C"],
        overrides=dict(n_envs=4, n_steps=5, frames=4 * 5 * 30, head_dim=16, net_arch=[16], val_every=10,
                       variance_checkpoints=2, variance_steps=20, vote_states=2, **_ATARI_LIKE),
    ),
    "ddpg": dict(
        preset="ddpg-explore",
        models=["DDPG", "SDDPG", "PN-DDPG", "TD3", "SA-TD3", "PN-TD3"],
        overrides=dict(envs=["MountainCarContinuous-v0"], frames=600, env_frames={}, env_solve_at={}, n_steps=50,
                       learning_starts=200, buffer_size=1_000, batch_size=32, net_arch=[16, 16], val_every=4,
                       solve_episodes=None, **_ATARI_LIKE),
    ),
    "acer": dict(
        preset="acer-minatar-t5",
        models=["ACER", "SACER", "NN-ACER"],
        overrides=dict(n_envs=4, n_steps=5, frames=4 * 5 * 30, learning_starts=100, buffer_size=500, lstm_hidden_size=16,
                       head_dim=16, val_every=10, **_ATARI_LIKE),
    ),
    "dqn": dict(
        preset="dqn",
        models=["DQN", "SA-DQN", "NN-DQN", "Greedy-DQN", "Eps10k-DQN", "QRDQN", "SA-QRDQN", "NN-QRDQN"],
        overrides=dict(frames=600, learning_starts=100, buffer_size=1_000, val_every=200, variance_checkpoints=2,
                       variance_steps=20, vote_states=2, **_ATARI_LIKE),
    ),
}  # fmt: skip
"""Each family's tiny protocol: a preset, its models, the overrides that make it a few seconds a model."""
ENV = {"a3c": "saac/MinAtar-Breakout-v0", "a2c": "saac/MinAtar-Breakout-v0", "acer": "saac/MinAtar-Breakout-v0",
       "dqn": "saac/MinAtar-Breakout-v0", "ddpg": "MountainCarContinuous-v0"}  # fmt: skip


def _feed(h: Any, value: Any, with_names: bool) -> None:
    """Feeds ``value`` into the hash ``h``: tensors by dtype, shape and bytes; containers in order
    (dict keys only ``with_names``); other leaves by ``repr`` (only ``with_names``)."""
    if isinstance(value, torch.Tensor):
        t = value.detach().cpu().contiguous()
        h.update(f"{t.dtype}{tuple(t.shape)}".encode())
        h.update(t.numpy().tobytes() if t.dtype != torch.bfloat16 else t.view(torch.int16).numpy().tobytes())
    elif isinstance(value, dict):
        for k, v in value.items():
            if with_names:
                h.update(repr(k).encode())
            _feed(h, v, with_names)
    elif isinstance(value, (list, tuple)):
        for v in value:
            _feed(h, v, with_names)
    elif isinstance(value, np.ndarray):
        h.update(value.tobytes())
    elif with_names:
        h.update(repr(value).encode())


def checkpoint_tensors(path: Path) -> dict[str, Any]:
    """Every ``.pth`` of an SB3 zip (the networks' state dicts, the optimizers' states), by name."""
    out: dict[str, Any] = {}
    with zipfile.ZipFile(path) as z:
        for name in sorted(n for n in z.namelist() if n.endswith(".pth")):
            out[name] = torch.load(io.BytesIO(z.read(name)), map_location="cpu", weights_only=False)
    return out


def digest(value: Any, with_names: bool = True) -> str:
    h = hashlib.sha256()
    _feed(h, value, with_names)
    return h.hexdigest()


def run_fingerprint(run_dir: Path) -> dict[str, str]:
    """The hashes of one finished protocol run (see the module docstring)."""
    state = json.loads((run_dir / "state.json").read_text())
    tensors = checkpoint_tensors(run_dir / state["checkpoint"])
    history = [{k: v for k, v in row.items() if k != "wall_s"} for row in state["history"]]
    return {
        "tensors": digest(tensors, with_names=False),
        "tensors_named": digest(tensors),
        "history": digest(json.dumps(history, sort_keys=True)),
        "tests": digest(json.dumps(state["tests"], sort_keys=True)),
    }


def family_fingerprints(family: str, directory: Path) -> dict[str, dict[str, str]]:
    """Trains ``family``'s models on its tiny protocol in ``directory``; their hashes by model name."""
    from saac.bench import RunOptions, from_preset, run
    from saac.bench.runner import run_dir

    spec = FAMILIES[family]
    overrides = {"envs": [ENV[family]], **spec["overrides"]}
    cfg = from_preset(spec["preset"], runs=1, models=spec["models"], **overrides)
    torch.set_num_threads(1)
    out = run(cfg, directory, RunOptions(executor="inline", progress=False))
    assert all(o["status"] == "done" for o in out), out
    return {m: run_fingerprint(run_dir(directory, cfg.envs[0], m, 0)) for m in spec["models"]}


def machine() -> dict[str, str]:
    """What the bits depend on besides the code: torch's version and the CPU kernels it picked."""
    return {"torch": torch.__version__, "cpu_capability": torch.backends.cpu.get_cpu_capability()}


__all__ = ["FAMILIES", "RECORDED", "checkpoint_tensors", "digest", "family_fingerprints", "machine", "run_fingerprint"]
