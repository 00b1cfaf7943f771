"""The compute floor of RecurrentA2C training, shared by the throughput benchmarks.

The floor of a model is its own network's work per update with the env removed: ``n_steps``
rollout forward passes (``policy.act``) on ``n_envs`` synthetic observations of the env's shape,
then the update (``model.train()``: truncated BPTT over the rollout, Adam step), at the same
batch and torch threads. Training can reach it only if the env and the rollout's bookkeeping are
hidden behind the network, so ``training steps/s / floor steps/s`` says how much of them shows.

    python benchmarks/floor.py --rounds 3
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from stable_baselines3.common.logger import Logger

import saac
from saac.cli import parse_dataclass_args


class Floor:
    """Times ``model``'s rollout forwards and update on synthetic observations (the model's
    envs are not touched; its buffer and optimiser are, so build a model for the floor alone).
    ``inference_mode``: the forwards under ``torch.inference_mode`` instead of ``no_grad``."""

    def __init__(self, model: saac.RecurrentA2C, seed: int = 0, inference_mode: bool = False) -> None:
        self.model = model
        self.grad_off = torch.inference_mode if inference_mode else torch.no_grad
        n, t_len = model.n_envs, model.n_steps
        rng = np.random.default_rng(seed)
        shape = tuple(model.observation_space.shape or ())
        self.obs = rng.standard_normal((t_len, n, *shape)).astype(np.float32)
        self.starts = np.zeros(n, np.float32)
        model.set_logger(Logger(None, []))  # train() records its losses; nothing is written
        self.state = model.policy.initial_state(n)

    def __call__(self) -> float:
        """Seconds of one update's network work: the forward passes plus the update."""
        m, policy, buf = self.model, self.model.policy, self.model.rollout_buffer
        device, n = m.device, m.n_envs
        starts = torch.as_tensor(self.starts, device=device)
        buf.reset(self.state)
        forward = 0.0
        for t in range(m.n_steps):
            t0 = time.perf_counter()
            with self.grad_off():
                obs = torch.as_tensor(self.obs[t], device=device)
                actions, values, log_probs, self.state, eps = policy.act(obs, self.state, starts)
                acts = actions.cpu().numpy()
            forward += time.perf_counter() - t0
            buf.add(self.obs[t], acts, np.zeros(n, np.float32), self.starts, values, log_probs, eps)  # not timed
        buf.compute_returns_and_advantage(torch.zeros(n, device=device), np.zeros(n, bool), m.gamma, m.gae_lambda)
        t0 = time.perf_counter()
        m.train()
        return forward + time.perf_counter() - t0


@dataclass
class Args:
    variant: str = "SA3C"
    """RecurrentA2C variant on saac/Seaquest-v0's shapes (the paper's trunk)."""
    n_envs: int = 16
    """environments per rollout."""
    n_steps: int = 20
    """steps per env per update (t_max)."""
    rounds: int = 3
    """interleaved timing rounds of one update each; each row keeps its best."""
    options: bool = False
    """also time the torch options tried against the default (channels_last conv weights): contiguous
    weights, forwards under inference_mode, torch.compile of the trunk (compiled before timing)."""


def main() -> None:
    from stable_baselines3.common.env_util import make_vec_env

    args = parse_dataclass_args(Args, __doc__.splitlines()[0])
    env = make_vec_env("saac:saac/Seaquest-v0", n_envs=args.n_envs)  # for the spaces and the width; never stepped

    def model() -> saac.RecurrentA2C:
        return saac.RecurrentA2C(args.variant, env, n_steps=args.n_steps, seed=0)

    rows = {"channels_last conv weights (the default)": Floor(model())}
    if args.options:
        contiguous = model()
        contiguous.policy.features_extractor.to(memory_format=torch.contiguous_format)
        rows["contiguous conv weights"] = Floor(contiguous)
        rows["forwards under inference_mode"] = Floor(model(), inference_mode=True)
        compiled = model()
        compiled.policy.features_extractor = torch.compile(compiled.policy.features_extractor)  # type: ignore[assignment]
        rows["torch.compile of the trunk"] = Floor(compiled)
    seconds: dict[str, list[float]] = {k: [] for k in rows}
    for k, floor in rows.items():  # warm-up: the optimiser state, and the compilation
        t = time.perf_counter()
        floor()
        print(f"warm-up {k}: {time.perf_counter() - t:.0f} s", flush=True)
    for _ in range(args.rounds):
        for k, floor in rows.items():
            seconds[k].append(floor())
    steps = args.n_envs * args.n_steps
    base = min(seconds["channels_last conv weights (the default)"])
    print(f"\nFloor of {args.variant} on saac/Seaquest-v0's shapes, {args.n_envs} x {args.n_steps}, "
          f"torch threads {torch.get_num_threads()}, {args.rounds} rounds (best; spread over rounds)")  # fmt: skip
    print(f"{'row':<44} {'steps/s':>9} {'spread':>8} {'vs default':>11}")
    for k, v in seconds.items():
        print(f"{k:<44} {steps / min(v):>9.1f} {(max(v) - min(v)) / min(v):>7.0%} {base / min(v):>11.2f}")
    env.close()


if __name__ == "__main__":
    main()
