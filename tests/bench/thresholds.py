"""Thresholds that a protocol run crosses at a known validation, from its own history or its
untrained score, so that a test of solving is not solved by construction."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from saac.bench.runner import ProtocolRun
from saac.eval.episodes import play


def untrained_score(cfg, model: str, folder: Path) -> float:
    """The validation score of ``model`` before training (its first validation), without training."""
    r = ProtocolRun(cfg, cfg.envs[0], model, 0, folder / f"untrained-{model}")
    scores = play(r.new_model(r.make_train_env()), r.eval_env, r.seeds.validation, cfg.val_episodes, "map", cfg.max_eval_steps)
    return float(np.mean(scores))


def first_solving(history: list[dict], threshold: float) -> int | None:
    """The first validation whose own episode and whose solve_episodes-episode mean reached ``threshold``."""
    return next(
        (h["update"] for h in history if h["val_mean"] >= threshold and (h["solve_mean"] or -math.inf) >= threshold), None
    )


def crossing(history: list[dict]) -> tuple[int, float]:
    """The first validation after update 0 that beats every earlier one, and a threshold between
    the two: a run with that ``solve_at`` solves there."""
    best = history[0]["val_mean"]
    for h in history[1:]:
        if h["val_mean"] > best:
            return h["update"], (best + h["val_mean"]) / 2
        best = max(best, h["val_mean"])
    raise AssertionError(f"no validation improved on the first one: {history}")
