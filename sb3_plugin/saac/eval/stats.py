"""The statistics of the paper's tables and curves (section 5.2, steps 4-5; Fig. 2)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MeanStd:
    """``mean +- std`` of ``n`` numbers (population std, ddof 0)."""

    mean: float
    std: float
    n: int

    def __str__(self) -> str:
        return f"{self.mean:.2f} ± {self.std:.2f}"


def mean_std(values: Sequence[float]) -> MeanStd:
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        raise ValueError("mean_std needs at least one value")
    return MeanStd(float(x.mean()), float(x.std()), int(x.size))


@dataclass(frozen=True)
class BestAvg:
    """Table 2's two columns for one model and env: ``best`` is the best run's test
    ``mu_i +- sigma_i`` (step 4), ``avg`` the ``mu +- sigma`` over the run means (step 5)."""

    best: MeanStd
    best_run: int
    avg: MeanStd
    run_means: tuple[float, ...]


def best_and_avg(run_scores: Sequence[Sequence[float]]) -> BestAvg:
    """From the test scores of each run (one list per run, one score per test episode)."""
    if len(run_scores) == 0:
        raise ValueError("best_and_avg needs the test scores of at least one run")
    per_run = [mean_std(s) for s in run_scores]
    best_run = int(np.argmax([m.mean for m in per_run]))
    means = tuple(m.mean for m in per_run)
    return BestAvg(per_run[best_run], best_run, mean_std(means), means)


def median_iqr(curves: Sequence[Sequence[float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median and interquartile range over runs at each point (Fig. 2); the curves are cut to the
    shortest so every point has every run."""
    if len(curves) == 0:
        raise ValueError("median_iqr needs at least one curve")
    length = min(len(c) for c in curves)
    x = np.asarray([np.asarray(c[:length], dtype=np.float64) for c in curves])
    q25, med, q75 = np.percentile(x, [25, 50, 75], axis=0)
    return med, q25, q75
