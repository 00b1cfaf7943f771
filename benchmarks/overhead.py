"""What the stochastic units cost, on the paper's Atari architecture (conv trunk on 3x80x80,
a 1024-wide shared layer, policy and value heads), one process, one table of ratios.

  update step      A2C loss forward + backward + Adam step on 16 envs x 20 steps of frames:
                   SA (stochastic="half") and NoisyNet heads against the deterministic twin
  acting           predict on 16 frames: vote over 5 and 50 sampled activations against MAP
  units            the SA layer (forward + backward, and forward alone, batch 320) in the Rust
                   core against the same layer written in plain PyTorch
Rows are timed in interleaved rounds and each keeps its median, so machine noise hits all alike.
Goals: SA update / twin <= 1.05; vote(5) / MAP <= 1.3; vote(50) / MAP <= 3; Rust / PyTorch <= 1.0.

    python benchmarks/overhead.py --rounds 9
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F

import saac
from saac.cli import parse_dataclass_args


@dataclass
class Args:
    n_envs: int = 16
    """environments per update (the batch is n_envs x n_steps frames)."""
    n_steps: int = 20
    """steps per environment per update (the paper's t_max)."""
    rounds: int = 9
    """interleaved timing rounds; each row keeps its median."""
    reps: int = 1
    """repetitions of an update inside one timed round."""
    fast_reps: int = 20
    """repetitions of the cheap rows (acting, the layer alone) inside one timed round."""
    seed: int = 0
    """torch seed."""


def parse_args() -> Args:
    return parse_dataclass_args(Args, __doc__.splitlines()[0])


def make_policy(policy: type, **kw) -> saac.StochasticActPolicy:
    obs_space = gym.spaces.Box(-5.0, 5.0, (3, 80, 80), np.float32)
    return policy(obs_space, gym.spaces.Discrete(18), lambda _: 5e-4, latent_dim=1024, **kw)


def update_step(
    policy: saac.StochasticActPolicy, obs: torch.Tensor, actions: torch.Tensor, returns: torch.Tensor
) -> Callable[[], None]:
    def step() -> None:
        values, log_prob, entropy = policy.evaluate_actions(obs, actions)
        adv = (returns - values.flatten()).detach()
        loss = -(adv * log_prob).mean() + 0.5 * F.mse_loss(returns, values.flatten()) - 0.01 * entropy.mean()
        policy.optimizer.zero_grad()
        loss.backward()
        policy.optimizer.step()

    return step


def reference_sa(h: torch.Tensor, layer: saac.nn.StochasticActivation) -> torch.Tensor:
    """The SA layer in plain PyTorch, as a user would write it (an x layer and a mu layer)."""
    wx, bx, wm, bm = layer.split_parameters()
    x = F.linear(h, wx, bx)
    mu = F.linear(h, wm, bm)
    z = mu + layer.sigma * torch.randn_like(mu)
    return F.leaky_relu(torch.cat([x, z], -1))


def main() -> None:
    args = parse_args()
    torch.manual_seed(args.seed)
    batch = args.n_envs * args.n_steps
    obs = torch.randn(batch, 3, 80, 80)
    actions = torch.randint(0, 18, (batch,))
    returns = torch.randn(batch)
    act_obs = obs[: args.n_envs]

    twin = make_policy(saac.StochasticActPolicy, stochastic="none")
    sa = make_policy(saac.StochasticActPolicy, stochastic="half")
    noisy = make_policy(saac.NoisyNetPolicy)
    vote5 = make_policy(saac.StochasticActPolicy, inference="vote", n_votes=5)
    vote50 = make_policy(saac.StochasticActPolicy, inference="vote", n_votes=50)
    for p in (sa, noisy, vote5, vote50):
        p.features_extractor.load_state_dict(twin.features_extractor.state_dict())

    layer = saac.nn.StochasticActivation(1024, 1024)
    h = torch.randn(batch, 1024, requires_grad=True)

    def units(fn: Callable[[], torch.Tensor], backward: bool = True) -> Callable[[], None]:
        def run() -> None:
            if backward:
                fn().sum().backward()
            else:
                with torch.no_grad():
                    fn()

        return run

    def acting(p: saac.StochasticActPolicy) -> Callable[[], None]:
        def run() -> None:
            with torch.no_grad():
                p._predict(act_obs, deterministic=True)

        return run

    rows: dict[str, Callable[[], None]] = {
        "update: deterministic twin": update_step(twin, obs, actions, returns),
        "update: SA (half)": update_step(sa, obs, actions, returns),
        "update: NoisyNet heads": update_step(noisy, obs, actions, returns),
        "act: MAP": acting(sa),
        "act: vote 5": acting(vote5),
        "act: vote 50": acting(vote50),
        "SA layer: plain PyTorch": units(lambda: reference_sa(h, layer)),
        "SA layer: Rust core": units(lambda: layer(h)),
        "SA forward: plain PyTorch": units(lambda: reference_sa(h, layer), backward=False),
        "SA forward: Rust core": units(lambda: layer(h), backward=False),
    }
    for run in rows.values():  # warm-up
        run()
    times: dict[str, list[float]] = {k: [] for k in rows}
    for _ in range(args.rounds):
        for k, run in rows.items():
            reps = args.reps if k.startswith("update") else args.fast_reps
            t = time.perf_counter()
            for _ in range(reps):
                run()
            times[k].append((time.perf_counter() - t) / reps)
    med = {k: statistics.median(v) for k, v in times.items()}

    print(
        f"\nOverhead on the paper's Atari architecture, batch {args.n_envs} x {args.n_steps}, torch threads {torch.get_num_threads()}"
    )
    print(f"{'row':<30} {'ms':>9}")
    for k, v in med.items():
        print(f"{k:<30} {v * 1e3:>9.2f}")
    print(f"\n{'ratio':<40} {'measured':>9} {'goal':>8}")
    checks = [
        ("SA update / twin update", med["update: SA (half)"] / med["update: deterministic twin"], 1.05),
        ("vote(5) / MAP", med["act: vote 5"] / med["act: MAP"], 1.3),
        ("vote(50) / MAP", med["act: vote 50"] / med["act: MAP"], 3.0),
        ("Rust SA layer / PyTorch reference", med["SA layer: Rust core"] / med["SA layer: plain PyTorch"], 1.0),
        ("Rust SA forward / PyTorch reference", med["SA forward: Rust core"] / med["SA forward: plain PyTorch"], 1.0),
        ("NoisyNet update / twin update", med["update: NoisyNet heads"] / med["update: deterministic twin"], None),
    ]
    for name, value, goal in checks:
        verdict = "reported" if goal is None else ("ok" if value <= goal else "MISSED")
        goal_s = "" if goal is None else f"<= {goal}"
        print(f"{name:<40} {value:>9.3f} {goal_s:>8} {verdict}")


if __name__ == "__main__":
    main()
