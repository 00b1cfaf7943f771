"""What the DQN family's exploration noise costs per update, one process, one table: SA-DQN (the SA
layer, z = mu in the update) and NN-DQN (NoisyNet-DQN: new factorised noise for the online and
the target network in every update) against saac's deterministic twin "DQN", and that twin
against SB3's own DQN on the same network.

An update is one gradient step of SB3's ``DQN.train``: a replay minibatch, the target network's
``max_a' Q'(s', a')``, the online ``Q(s, a)``, the Huber loss, backward, RMSprop. The models are
the ``dqn`` preset's (MinAtar's network: a 16-filter 3x3 conv and a 128 layer, which is SA-DQN's
SA layer and NN-DQN's noisy layer; batch 32; centered RMSprop; no gradient clipping) on
``MinAtarVecEnv`` frames in their replay buffer; SB3's DQN has ``saac.MinAtarTrunk`` (the conv and
the 128 layer) and no further layers, the same sizes. A training step (one action, one env step,
one update, as ``learn`` does with one env; epsilon 0 in every row, so that each action is a
forward pass) is timed as well and reported. Rows are timed in interleaved rounds (each row
leading a round in turn); each keeps its best round, the spread over rounds is printed; wall
time and the process's CPU time are both kept (one torch thread: CPU time is the work done,
which a busy machine disturbs less). Goals, on the update: SA-DQN / DQN <= 1.1, NN-DQN / DQN <= 1.1, saac's
DQN / SB3's DQN <= 1.05 (judged on CPU time; the wall-clock ratio beside it). saac's models train
with ``saac.optim.RMSprop`` (the fused step); the wrapper's own cost is measured on a twin with
torch's RMSprop, as SB3's DQN has, and the fused step's gain is a row of its own.

    python benchmarks/dqn_overhead.py --rounds 15 --updates 200
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import stable_baselines3 as sb3
import torch

import saac
from saac.algos.dqn.settings import MINATAR_DQN
from saac.cli import parse_dataclass_args


@dataclass
class Args:
    game: str = "Breakout"
    """MinAtar game whose frames fill the replay buffers."""
    batch_size: int = MINATAR_DQN.batch_size
    """replay minibatch per update (MinAtar's 32)."""
    neg_log_var: float = 4.0
    """SA-DQN's s = -log variance (the dqn preset's 4)."""
    warmup: int = 2_000
    """random env steps that fill each replay buffer before timing."""
    updates: int = 200
    """gradient steps per timed round of the update rows."""
    train_steps: int = 200
    """env steps (each with its update) per timed round of the training-step rows."""
    rounds: int = 15
    """interleaved timing rounds; each row keeps its best (many short rounds ride out a busy machine)."""
    threads: int = 1
    """torch threads (1 gives stable timings on shared machines)."""
    seed: int = 0
    """seed of every model and env."""


def parse_args() -> Args:
    return parse_dataclass_args(Args, __doc__.splitlines()[0])


def timed(fn: Callable[[], Any]) -> tuple[float, float]:
    """(wall s, process CPU s) of one call."""
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def main() -> None:
    args = parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)

    def env() -> saac.MinAtarVecEnv:
        return saac.MinAtarVecEnv(args.game, 1, seed=args.seed)

    common: dict[str, Any] = dict(seed=args.seed, learning_starts=args.warmup, batch_size=args.batch_size, device="cpu")
    minatar = dict(defaults="minatar", **common)
    sb3_kwargs = dict(
        learning_rate=MINATAR_DQN.learning_rate, buffer_size=MINATAR_DQN.buffer_size, train_freq=1, gradient_steps=1,
        target_update_interval=MINATAR_DQN.target_update_interval, gamma=MINATAR_DQN.gamma, max_grad_norm=math.inf,
        exploration_initial_eps=0.0, exploration_final_eps=0.0, **common,
    )  # fmt: skip
    sb3_policy = dict(features_extractor_class=saac.MinAtarTrunk, net_arch=[], optimizer_class=torch.optim.RMSprop,
                      optimizer_kwargs=MINATAR_DQN.optimizer_kwargs())  # fmt: skip
    torch_rmsprop = dict(optimizer_class=torch.optim.RMSprop, optimizer_kwargs=MINATAR_DQN.optimizer_kwargs())
    models: dict[str, Any] = {
        "SB3 DQN (MinAtarTrunk)": sb3.DQN("MlpPolicy", env(), policy_kwargs=sb3_policy, **sb3_kwargs),
        "DQN": saac.DQN("DQN", env(), epsilon_greedy=False, **minatar),
        "DQN, torch's RMSprop": saac.DQN("DQN", env(), epsilon_greedy=False, policy_kwargs=torch_rmsprop, **minatar),
        "SA-DQN": saac.DQN("SA-DQN", env(), policy_kwargs=dict(neg_log_var=args.neg_log_var), **minatar),
        "NN-DQN": saac.DQN("NN-DQN", env(), **minatar),
    }
    params = {k: sum(p.numel() for p in m.q_net.parameters() if p.requires_grad) for k, m in models.items()}
    for m in models.values():  # fill the buffer, then an untimed stretch past learning_starts
        m.learn(args.warmup + args.train_steps)
    update = {k: ([], []) for k in models}
    step = {k: ([], []) for k in models}
    names = list(models)
    for r in range(args.rounds):
        order = names[r % len(names) :] + names[: r % len(names)]  # each row leads a round in turn: no place is favoured
        for name in order:
            m = models[name]
            w, c = timed(lambda m=m: m.train(gradient_steps=args.updates, batch_size=args.batch_size))
            update[name][0].append(w / args.updates)
            update[name][1].append(c / args.updates)
        for name in order:
            m = models[name]
            w, c = timed(lambda m=m: m.learn(args.train_steps, reset_num_timesteps=False))
            step[name][0].append(w / args.train_steps)
            step[name][1].append(c / args.train_steps)

    print(f"\nDQN-family update on MinAtar {args.game} frames (conv 16 + 128, batch {args.batch_size}, centered RMSprop), "
          f"{args.rounds} rounds x {args.updates} updates / {args.train_steps} training steps, torch threads "
          f"{torch.get_num_threads()}; trainable Q-network parameters: "
          + ", ".join(f"{k} {v:,}" for k, v in params.items()))  # fmt: skip
    print(f"{'row':<40} {'best ms':>8} {'median ms':>10} {'spread':>7} {'best CPU ms':>12} {'CPU spread':>11}")
    for label, table in (("update", update), ("training step", step)):
        for k, (wall, cpu) in table.items():
            print(f"{label + ': ' + k:<40} {min(wall) * 1e3:>8.3f} {statistics.median(wall) * 1e3:>10.3f} "
                  f"{(max(wall) - min(wall)) / min(wall):>7.0%} {min(cpu) * 1e3:>12.3f} {(max(cpu) - min(cpu)) / min(cpu):>11.0%}")  # fmt: skip

    def ratio(table: dict[str, tuple[list[float], list[float]]], a: str, b: str, cpu: bool) -> float:
        i = 1 if cpu else 0
        return min(table[a][i]) / min(table[b][i])

    print(f"\n{'ratio (best rounds)':<44} {'CPU':>7} {'wall':>7} {'goal':>8}")
    checks = [
        ("update: SA-DQN / DQN", update, "SA-DQN", "DQN", 1.1),
        ("update: NN-DQN / DQN", update, "NN-DQN", "DQN", 1.1),
        ("update: DQN (saac twin) / SB3 DQN", update, "DQN, torch's RMSprop", "SB3 DQN (MinAtarTrunk)", 1.05),
        ("update: fused RMSprop / torch's (saac DQN)", update, "DQN", "DQN, torch's RMSprop", None),
        ("training step: SA-DQN / DQN", step, "SA-DQN", "DQN", None),
        ("training step: NN-DQN / DQN", step, "NN-DQN", "DQN", None),
        ("training step: DQN (saac twin) / SB3 DQN", step, "DQN, torch's RMSprop", "SB3 DQN (MinAtarTrunk)", None),
        ("training step: fused RMSprop / torch's", step, "DQN", "DQN, torch's RMSprop", None),
    ]
    for name, table, a, b, goal in checks:
        cpu, wall = ratio(table, a, b, True), ratio(table, a, b, False)
        verdict = "reported" if goal is None else ("ok" if cpu <= goal else "MISSED")
        goal_s = "" if goal is None else f"<= {goal}"
        print(f"{name:<44} {cpu:>7.3f} {wall:>7.3f} {goal_s:>8} {verdict}")


if __name__ == "__main__":
    main()
