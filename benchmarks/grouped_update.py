"""What grouping R runs into one network saves on MinAtar DQN's update: ms per update per run, R
separate Q-networks against their group (``saac.nn.grouped``), one process, one table.

One update of one run is MinAtar DQN's: the online Q-network forward on a batch of 32 frames, the
target network's on the next frames (no gradient), the Huber TD loss, backward, and one centered
RMSprop step (lr 2.5e-4, alpha 0.95, momentum 0.95, eps 0.01). "separate" steps R of ``saac.DQN``'s
own Q-networks (``defaults="minatar"``: conv 16 3x3, the 128-wide layer, the head) one after the
other, each with its own ``saac.optim.RMSprop``; "grouped" builds one grouped network from those
same modules (``GroupedConv2d``, ``GroupedStochasticActivation``, ``GroupedLinear``) and takes
one step of ``saac.optim.GroupedRMSprop`` on the sum of the runs' losses (each its own batch
mean). Rows are timed in interleaved rounds (each row leading a round in turn) on one torch
thread; each prints the min, median and max over rounds, and the ratio separate / grouped per run
(from the medians; above 1: grouping saves).

    python benchmarks/grouped_update.py --rounds 7 --updates 50
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import torch
from torch import nn
from torch.nn import functional as F

import saac
from saac.algos.dqn.settings import MINATAR_DQN
from saac.cli import parse_dataclass_args
from saac.nn.grouped import GroupedConv2d, GroupedLinear, GroupedStochasticActivation
from saac.optim import GroupedRMSprop, RMSprop


@dataclass
class Args:
    game: str = "Breakout"
    """MinAtar game whose frame and action count size the network."""
    runs: list[int] = field(default_factory=lambda: [1, 2, 5, 10])
    """the run counts R to time."""
    batch: int = 32
    """minibatch per run (MinAtar DQN's 32)."""
    updates: int = 50
    """updates per timed round."""
    rounds: int = 7
    """interleaved timing rounds."""
    threads: int = 1
    """torch threads (1: the per-run process of a study, and stable timings on shared machines)."""
    seed: int = 0
    """seed of the networks and batches."""


def parse_args() -> Args:
    return parse_dataclass_args(Args, __doc__.splitlines()[0])


class GroupedQ(nn.Module):
    """R of ``saac.DQN``'s MinAtar Q-networks (conv, ReLU, flatten, the SA layer with
    ``stochastic='none'``, the head) as one."""

    def __init__(self, nets: list[Any], generators: list[torch.Generator]) -> None:
        super().__init__()
        self.conv = GroupedConv2d.from_modules([n.features_extractor.cnn[0] for n in nets])
        self.sa = GroupedStochasticActivation.from_modules([n.sa for n in nets], generators)
        self.head = GroupedLinear.from_modules([n.head for n in nets])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(self.sa(F.relu(self.conv(obs)).flatten(2)))


def td_loss(
    q: torch.Tensor, q_next: torch.Tensor, action: torch.Tensor, reward: torch.Tensor, done: torch.Tensor
) -> torch.Tensor:
    """The Huber TD loss of each run, its mean over its batch (batch and action on the last axes)."""
    target = reward + MINATAR_DQN.gamma * (1.0 - done) * q_next.max(-1).values
    # gathered on the flattened (runs x batch, actions) table: gather's backward on the 3-d one
    # takes torch's slow scatter path (about 0.8 ms at R = 10)
    chosen = q.reshape(-1, q.shape[-1]).gather(1, action.reshape(-1, 1)).view(action.shape)
    return F.smooth_l1_loss(chosen, target, reduction="none").mean(-1)


def batches(runs: int, batch: int, shape: tuple[int, ...], actions: int, seed: int) -> dict[str, torch.Tensor]:
    """A fixed random minibatch per run (binary MinAtar-like frames), run axis first."""
    g = torch.Generator().manual_seed(seed)
    return {
        "obs": (torch.rand((runs, batch, *shape), generator=g) < 0.1).float(),
        "next_obs": (torch.rand((runs, batch, *shape), generator=g) < 0.1).float(),
        "action": torch.randint(0, actions, (runs, batch), generator=g),
        "reward": (torch.rand((runs, batch), generator=g) < 0.2).float(),
        "done": (torch.rand((runs, batch), generator=g) < 0.05).float(),
    }


def separate_update(models: list[saac.DQN], b: dict[str, torch.Tensor]) -> Callable[[], None]:
    """One update of each of the R runs' own Q-networks, one after the other."""
    opts = [RMSprop(m.q_net.parameters(), lr=MINATAR_DQN.learning_rate, **MINATAR_DQN.optimizer_kwargs()) for m in models]

    def update() -> None:
        for r, (m, opt) in enumerate(zip(models, opts)):
            with torch.no_grad():
                q_next = m.q_net_target(b["next_obs"][r])
            loss = td_loss(m.q_net(b["obs"][r]), q_next, b["action"][r], b["reward"][r], b["done"][r])
            opt.zero_grad()
            loss.backward()
            opt.step()

    return update


def grouped_update(models: list[saac.DQN], b: dict[str, torch.Tensor], seed: int) -> Callable[[], None]:
    """One update of the R runs' group: one forward, one backward, one optimizer step."""
    gens = [torch.Generator().manual_seed(seed + r) for r in range(len(models))]
    online = GroupedQ([m.q_net for m in models], gens)
    target = GroupedQ([m.q_net_target for m in models], gens)
    opt = GroupedRMSprop(online.parameters(), runs=len(models), lr=MINATAR_DQN.learning_rate, **MINATAR_DQN.optimizer_kwargs())
    with torch.no_grad():  # the group computes each run's own network
        q = online(b["obs"])
        for r, m in enumerate(models):
            torch.testing.assert_close(q[r], m.q_net(b["obs"][r]), rtol=1e-5, atol=1e-6)

    def update() -> None:
        with torch.no_grad():
            q_next = target(b["next_obs"])
        loss = td_loss(online(b["obs"]), q_next, b["action"], b["reward"], b["done"]).sum()
        opt.zero_grad()
        loss.backward()
        opt.step()

    return update


def timed(fn: Callable[[], None], n: int) -> float:
    """Wall seconds per call, over ``n`` calls."""
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def main() -> None:
    args = parse_args()
    torch.set_num_threads(args.threads)
    env = gym.make(f"saac/MinAtar-{args.game}-v0")
    shape, actions = tuple(env.observation_space.shape), int(env.action_space.n)  # type: ignore[arg-type, attr-defined]
    models = []
    for r in range(max(args.runs)):
        torch.manual_seed(args.seed + r)
        models.append(saac.DQN("DQN", env, defaults="minatar", buffer_size=1000, device="cpu", seed=args.seed + r))
    rows: dict[str, tuple[int, Callable[[], None]]] = {}
    for runs in args.runs:
        b = batches(runs, args.batch, shape, actions, args.seed)
        rows[f"grouped, R = {runs}"] = (runs, grouped_update(models[:runs], b, args.seed))  # built before any update
        rows[f"separate, R = {runs}"] = (runs, separate_update(models[:runs], b))
    for _, fn in rows.values():  # warm up: first-call allocations, the optimizers' state
        fn()
    times: dict[str, list[float]] = {k: [] for k in rows}
    names = list(rows)
    for i in range(args.rounds):
        for name in names[i % len(names) :] + names[: i % len(names)]:  # each row leads a round in turn
            runs, fn = rows[name]
            times[name].append(timed(fn, args.updates) / runs)

    print(
        f"\nMinAtar {args.game} DQN update, batch {args.batch} per run; {args.rounds} rounds x {args.updates} updates, "
        f"torch threads {torch.get_num_threads()}"
    )
    print(f"{'row':<20} {'min ms/run':>11} {'median':>8} {'max':>8}")
    for k, t in times.items():
        print(f"{k:<20} {min(t) * 1e3:>11.3f} {statistics.median(t) * 1e3:>8.3f} {max(t) * 1e3:>8.3f}")
    print(f"\n{'R':>3} {'separate / grouped per run (medians)':>38} {'(mins)':>8}")
    for runs in args.runs:
        s, g = times[f"separate, R = {runs}"], times[f"grouped, R = {runs}"]
        print(f"{runs:>3} {statistics.median(s) / statistics.median(g):>38.2f} {min(s) / min(g):>8.2f}")


if __name__ == "__main__":
    main()
