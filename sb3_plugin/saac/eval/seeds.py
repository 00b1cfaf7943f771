"""The protocol's seeds (paper section 5.2): training, one validation seed, test seeds; disjoint."""

from __future__ import annotations

from dataclasses import dataclass

from saac import validation


@dataclass(frozen=True)
class SeedPlan:
    """Seeds of the evaluation protocol (section 5.2, steps 1-3).

    Validation uses ``base`` (a seed no training env sees), testing ``base + 1 .. base + n_test``;
    run ``r`` trains its ``n_envs`` envs on ``train_seed(r) + i`` (SB3's ``VecEnv.seed`` offsets
    each env by its index) and seeds torch with ``train_seed(r)``. Runs sit in blocks of
    ``block`` seeds above the evaluation seeds, so no two sets ever meet.
    """

    base: int = 0
    n_envs: int = 16
    n_test: int = 10

    def __post_init__(self) -> None:
        validation.integer("base", self.base, low=0)
        validation.integer("n_envs", self.n_envs, low=1)
        validation.integer("n_test", self.n_test, low=1)

    @property
    def block(self) -> int:
        return max(1000, self.n_envs, self.n_test + 1)

    @property
    def validation(self) -> int:
        return self.base

    @property
    def test(self) -> list[int]:
        return [self.base + 1 + i for i in range(self.n_test)]

    def train_seed(self, run: int) -> int:
        validation.integer("run", run, low=0)
        return self.base + self.block * (run + 1)

    def training(self, run: int) -> list[int]:
        start = self.train_seed(run)
        return [start + i for i in range(self.n_envs)]
