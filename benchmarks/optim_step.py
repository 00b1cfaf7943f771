"""What the fused RMSprop step saves: ``saac.optim.RMSprop`` against ``torch.optim.RMSprop``, one
process, one table.

One ``optimizer.step()`` with MinAtar's DQN settings (centered, momentum 0.95, alpha 0.95, eps
0.01) over the trainable parameters of the ``dqn`` preset's Q-networks: DQN's and SA-DQN's
(conv 16 + 128 + the head, 132,179 weights) and NN-DQN's (its noisy layers' mu and sigma,
263,766), and plain RMSprop (SB3's A2C settings: alpha 0.99, eps 1e-5) on the first. Rows are
timed in interleaved rounds (each row leading a round in turn); each keeps its best round and
prints the spread over rounds, in wall and process CPU time, on one torch thread. Goal: fused /
torch <= 0.5 on every parameter set (judged on CPU time).

    python benchmarks/optim_step.py --rounds 15 --steps 300
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import torch

import saac
from saac.algos.dqn.settings import MINATAR_DQN
from saac.cli import parse_dataclass_args
from saac.optim import RMSprop


@dataclass
class Args:
    game: str = "Breakout"
    """MinAtar game whose network sizes the parameter sets."""
    steps: int = 300
    """optimizer steps per timed round."""
    rounds: int = 15
    """interleaved timing rounds; each row keeps its best."""
    threads: int = 1
    """torch threads (1 gives stable timings on shared machines)."""
    seed: int = 0
    """seed of the networks and gradients."""


def parse_args() -> Args:
    return parse_dataclass_args(Args, __doc__.splitlines()[0])


def q_parameters(variant: str, game: str) -> list[torch.Tensor]:
    """The trainable parameters of ``variant``'s Q-network under the ``dqn`` preset's settings."""
    env = gym.make(f"saac/MinAtar-{game}-v0")
    model = saac.DQN(variant, env, defaults="minatar", device="cpu")
    return [p.detach() for p in model.q_net.parameters() if p.requires_grad]


def stepper(cls: type[torch.optim.RMSprop], shapes: list[torch.Tensor], seed: int, **kwargs) -> Callable[[], None]:
    """An optimizer over fresh copies of ``shapes`` with fixed gradients, warmed by one step."""
    g = torch.Generator().manual_seed(seed)
    params = [torch.nn.Parameter(torch.randn(p.shape, generator=g)) for p in shapes]
    for p in params:
        p.grad = torch.randn(p.shape, generator=g) * 1e-2
    opt = cls(params, lr=MINATAR_DQN.learning_rate, **kwargs)
    opt.step()
    return opt.step


def timed(fn: Callable[[], None], n: int) -> tuple[float, float]:
    """(wall s, process CPU s) per call, over ``n`` calls."""
    w, c = time.perf_counter(), time.process_time()
    for _ in range(n):
        fn()
    return (time.perf_counter() - w) / n, (time.process_time() - c) / n


def main() -> None:
    args = parse_args()
    torch.set_num_threads(args.threads)
    sets = {"DQN / SA-DQN": q_parameters("DQN", args.game), "NN-DQN": q_parameters("NN-DQN", args.game)}
    settings = {"centered, momentum": MINATAR_DQN.optimizer_kwargs(), "plain": dict(alpha=0.99, eps=1e-5)}
    rows: dict[str, Callable[[], None]] = {}
    cases = [(s, k) for s in sets for k in settings if not (s == "NN-DQN" and k == "plain")]
    for set_name, kind in cases:
        for label, cls in (("torch", torch.optim.RMSprop), ("fused", RMSprop)):
            rows[f"{label}: {set_name}, {kind}"] = stepper(cls, sets[set_name], args.seed, **settings[kind])
    times: dict[str, tuple[list[float], list[float]]] = {k: ([], []) for k in rows}
    names = list(rows)
    for r in range(args.rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:  # each row leads a round in turn
            w, c = timed(rows[name], args.steps)
            times[name][0].append(w)
            times[name][1].append(c)

    sizes = ", ".join(f"{k} {sum(p.numel() for p in v):,}" for k, v in sets.items())
    print(
        f"\nRMSprop step, {args.rounds} rounds x {args.steps} steps, torch threads {torch.get_num_threads()}; parameters: {sizes}"
    )
    print(f"{'row':<40} {'best us':>9} {'median us':>10} {'spread':>7} {'best CPU us':>12} {'CPU spread':>11}")
    for k, (wall, cpu) in times.items():
        print(f"{k:<40} {min(wall) * 1e6:>9.1f} {statistics.median(wall) * 1e6:>10.1f} "
              f"{(max(wall) - min(wall)) / min(wall):>7.0%} {min(cpu) * 1e6:>12.1f} {(max(cpu) - min(cpu)) / min(cpu):>11.0%}")  # fmt: skip
    print(f"\n{'ratio fused / torch (best rounds)':<40} {'CPU':>7} {'wall':>7} {'goal':>8}")
    for set_name, kind in cases:
        a, b = times[f"fused: {set_name}, {kind}"], times[f"torch: {set_name}, {kind}"]
        cpu, wall = min(a[1]) / min(b[1]), min(a[0]) / min(b[0])
        print(f"{set_name + ', ' + kind:<40} {cpu:>7.3f} {wall:>7.3f} {'<= 0.5':>8} {'ok' if cpu <= 0.5 else 'MISSED'}")


if __name__ == "__main__":
    main()
