"""MinAtar's published learning curves (Young & Tian 2019), as numbers, so that a study on
``saac/MinAtar-<Game>-v0`` can put them beside its own scores at the same frames.

Source: the learning-curve figure of MinAtar's README (``img/learning_curves.gif``, the curves of
the paper; Seaquest's predate MinAtar 1.0.11's oxygen fix): DQN (their smaller network, replay)
and online actor-critic with eligibility traces, AC(lambda = 0.8) and AC(0); each curve the mean of
30 runs of the "moving average of returns over 100 episodes" during training (the behaviour
policy's returns: epsilon-greedy for DQN, sampled actions for AC), on the full set of 6 actions
with sticky actions 0.1. Read off the figure here, by the curves' colours, at every 0.1M frames
from 0.1M to 5M (the median of the curve's pixels within 0.05M frames of each point; 5M from the
last 0.03M). A value is good to about the line's half width: 0.15 (Seaquest, Breakout, Asterix),
0.4 (Freeway), 1.4 (SpaceInvaders). ``None`` where another curve hides this one.

These are a reference, not a like-for-like baseline: saac's ids have each game's minimal action
set and a 10,000-step limit, and saac's tables score the trained agent on the test seeds
(:mod:`saac.bench`), not the returns seen while training.
"""

from __future__ import annotations

import re

FRAMES: tuple[int, ...] = tuple(100_000 * i for i in range(1, 51))
"""The frames each published value is read at (0.1M, 0.2M, ..., 5M)."""

CURVES = ("DQN", "AC(0.8)", "AC(0)")
"""The published agents: DQN (Young & Tian's smaller network), AC(lambda) at lambda 0.8 and 0."""

# fmt: off
MINATAR_PUBLISHED: dict[str, dict[str, tuple[float | None, ...]]] = {
    "Seaquest": {
        "DQN": (
            0.6, 0.7, 0.8, 0.8, 0.9, 0.9, 0.9, 1.0, 1.0, 1.0,
            1.1, 1.2, 1.4, 1.7, 2.1, 2.5, 3.1, 3.6, 4.2, 4.9,
            5.6, 6.5, 7.4, 8.3, 9.0, 9.9, 10.5, 11.7, 12.7, 13.0,
            12.3, 13.4, 14.4, 15.4, 16.0, 16.8, 17.4, 17.5, 17.1, 17.8,
            17.8, 18.5, 18.8, 19.1, 20.1, 19.5, 19.8, 20.0, 19.9, 20.4,
        ),
        "AC(0.8)": (
            0.5, 0.6, 0.7, 0.8, 0.8, None, 0.9, 0.9, None, 0.8,
            1.0, 1.0, 1.0, 1.0, 1.1, 1.2, 1.4, 1.6, 1.8, 2.1,
            2.5, 2.9, 3.2, 3.6, 3.9, 4.4, 4.8, 5.3, 5.7, 6.3,
            6.7, 7.3, 7.7, 8.6, 8.8, 9.6, 9.6, 10.2, 9.7, 11.4,
            12.1, 12.5, 13.3, 13.1, 13.3, 14.2, 13.6, 14.5, 14.6, 15.7,
        ),
        "AC(0)": (
            0.3, 0.4, 0.5, 0.6, 0.6, 0.7, 0.7, 0.7, 0.8, 0.8,
            0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.9, 0.9, 1.0, 1.1,
            1.2, 1.3, 1.6, 1.9, 2.2, 2.6, 3.2, 3.6, 4.1, 4.6,
            5.0, 5.4, 5.9, 6.2, 6.5, 6.6, 6.8, 6.9, 7.0, 7.1,
            7.1, 7.1, 7.2, 7.2, 7.2, 7.2, 7.2, 7.2, 7.3, 7.4,
        ),
    },
    "Breakout": {
        "DQN": (
            4.6, 6.1, 7.2, 8.2, 8.3, 8.6, 8.7, 8.8, 8.8, 9.2,
            9.3, 9.3, 9.5, 9.6, 9.4, 9.7, 9.6, 9.7, 9.6, 9.7,
            9.6, 9.7, 9.8, 9.8, 9.8, 9.8, 9.9, 9.9, 9.9, 10.0,
            10.0, 10.0, 10.0, 10.1, 9.9, 10.0, 10.1, 10.0, 10.0, 10.0,
            9.9, 10.0, 10.0, 10.1, 10.0, 10.1, 10.1, 10.0, 10.1, 10.0,
        ),
        "AC(0.8)": (
            3.7, 5.1, 6.0, 6.5, 7.0, 7.7, 8.2, 8.8, 9.3, 10.0,
            10.4, 10.8, 11.3, 11.5, 12.4, 12.8, 13.4, 13.6, 14.0, 14.2,
            14.6, 14.9, 15.3, 15.5, 15.6, 15.8, 16.1, 16.4, 16.7, 16.8,
            16.9, 17.0, 17.2, 17.2, 16.7, 17.3, 17.5, 17.4, 17.5, 17.6,
            17.4, 17.1, 17.3, 17.5, 17.0, 17.0, 17.3, 17.3, 17.4, 17.7,
        ),
        "AC(0)": (
            3.0, 3.9, 4.8, 5.0, 5.4, 5.9, 6.3, 6.6, 7.0, 7.4,
            8.0, 8.6, 9.0, 9.6, 9.9, 10.2, 10.9, 11.5, 11.8, 12.1,
            12.4, 12.5, 12.8, 12.8, 13.5, 13.4, 13.4, 13.7, 13.9, 14.0,
            14.2, 14.3, 14.5, 14.7, 14.8, 15.0, 15.4, 15.2, 15.2, 15.5,
            15.4, 15.2, 15.5, 14.9, 15.2, 15.3, 14.8, 15.1, 15.5, 15.5,
        ),
    },
    "Asterix": {
        "DQN": (
            None, 0.8, 0.9, 0.9, 1.0, 1.2, 1.6, 2.5, 4.3, 7.2,
            9.3, 10.9, 12.0, 12.4, 13.0, 13.2, 13.7, 14.0, 14.2, 14.3,
            14.6, 14.3, 14.5, 14.9, 15.5, 15.2, 15.4, 15.6, 15.4, 15.6,
            16.0, 15.6, 15.9, 15.9, 16.0, 15.9, 16.5, 16.5, 16.6, 16.5,
            16.3, 16.6, 16.5, 16.6, 16.4, 16.5, 16.5, 16.9, 16.7, 17.2,
        ),
        "AC(0.8)": (
            None, None, None, None, 0.7, 0.7, 0.7, 0.7, 0.8, 0.8,
            0.9, 1.2, 1.5, 1.9, 2.4, 3.1, 3.8, 4.8, 5.4, 6.5,
            7.5, 8.4, 8.9, 10.0, 10.4, 10.9, 11.5, 12.4, 12.9, 13.4,
            13.9, 14.3, 14.5, 15.1, 15.4, 15.6, 16.0, 16.1, 16.6, 17.0,
            16.9, 17.6, 18.2, 18.0, 18.2, 18.2, 18.6, 18.8, 18.7, 18.9,
        ),
        "AC(0)": (
            0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.6,
            0.6, 0.7, 1.0, 1.5, 2.2, 3.3, 4.5, 6.0, 7.4, 8.7,
            9.5, 10.3, 11.5, 12.0, 12.4, 13.1, 13.2, 13.9, 14.5, 15.3,
            15.5, 16.1, 16.3, 16.7, 16.9, 17.0, 17.6, 18.2, 18.1, 18.3,
            18.9, 18.9, 19.3, 19.5, 19.7, 19.9, 19.9, 19.9, 20.0, 20.5,
        ),
    },
    "Freeway": {
        "DQN": (
            5.6, 5.6, 10.6, 23.2, 34.4, 40.9, 44.4, 46.1, 47.0, 47.9,
            48.5, 49.1, 49.4, 49.9, 50.4, 50.8, 50.9, 50.9, 50.8, 50.8,
            50.8, 50.7, 50.6, 50.6, 50.6, 50.5, 50.5, 50.4, 50.4, 50.3,
            50.3, 50.2, 50.2, 50.1, 50.1, 50.2, 50.2, 50.2, 50.1, 50.0,
            49.9, 50.1, 50.1, 50.1, 50.1, 50.1, 50.1, 50.2, 50.3, 50.3,
        ),
        "AC(0.8)": (
            None, None, None, None, None, None, None, None, None, None,
            0.7, 0.8, 1.3, 2.1, 3.0, 4.4, 6.3, 8.7, 11.5, 14.5,
            17.7, 21.3, 25.2, 29.0, 32.5, 35.9, 38.9, 41.3, 42.8, 43.6,
            44.2, 44.6, None, None, 45.9, None, None, None, None, None,
            46.9, 46.9, 47.1, 47.1, 47.2, 47.3, 47.4, 47.4, 47.5, 47.6,
        ),
        "AC(0)": (
            0.2, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3,
            0.3, 0.3, 0.2, 0.3, 0.5, 1.1, 2.2, 3.8, 5.8, 8.4,
            11.8, 15.4, 19.8, 24.5, 29.2, 33.7, 37.6, 40.5, 42.3, 43.4,
            44.5, 45.0, 45.2, 45.4, 45.6, 45.9, 46.0, 46.1, 46.3, 46.4,
            46.5, 46.5, 46.7, 46.7, 46.7, 46.8, 46.9, 46.9, 46.8, 47.0,
        ),
    },
    "SpaceInvaders": {
        "DQN": (
            16.7, 21.4, 23.3, 26.3, 28.0, 27.7, 28.1, 29.2, 31.1, 32.9,
            33.8, 35.9, 37.0, 37.5, 38.6, 39.8, 39.8, 40.2, 40.2, 41.6,
            41.4, 41.9, 41.6, 42.6, 42.9, 43.6, 43.8, 44.2, 43.5, 44.1,
            44.1, 44.9, 43.8, 44.4, 44.1, 44.2, 44.5, 44.1, 43.6, 44.3,
            44.5, 44.5, 44.2, 44.1, 44.1, 44.7, 44.1, 43.8, 43.6, 43.6,
        ),
        "AC(0.8)": (
            7.8, 11.0, 19.0, 24.7, 27.0, 29.2, 35.0, 37.9, 43.4, 52.3,
            59.1, 68.9, 74.2, 80.4, 85.1, 90.2, 95.2, 100.0, 104.7, 106.4,
            112.5, 118.9, 122.5, 126.7, 130.0, 133.3, 135.3, 137.1, 137.5, 141.9,
            146.5, 149.8, 148.5, 155.8, 160.3, 157.9, 161.9, 161.9, 162.3, 168.0,
            168.2, 166.9, 171.0, 173.5, 177.4, 177.1, 180.4, 178.1, 182.9, 185.8,
        ),
        "AC(0)": (
            5.1, 10.7, 26.2, 29.4, 30.7, 31.5, 32.7, 33.8, 39.5, 48.9,
            55.8, 65.3, 71.2, 78.1, 80.3, 83.2, 87.4, 92.8, 95.4, 97.8,
            100.0, 103.5, 107.9, 109.4, 110.4, 112.2, 114.3, 120.2, 121.4, 122.2,
            125.9, 130.2, 130.2, 131.5, 130.3, 135.1, 131.6, 133.5, 134.0, 133.9,
            136.6, 139.1, 139.9, 143.0, 141.8, 140.9, 141.0, 146.3, 145.4, 145.4,
        ),
    },
}
# fmt: on
"""Per game and agent, the published curve's value at each of :data:`FRAMES`."""


def minatar_game(env_id: str) -> str | None:
    """The MinAtar game of a saac id (``saac/MinAtar-Breakout-v0`` -> ``"Breakout"``), else None."""
    m = re.fullmatch(r"(?:saac/)?MinAtar-(\w+)-v\d+", env_id)
    return m.group(1) if m and m.group(1) in MINATAR_PUBLISHED else None


def published_at(game: str, frames: int) -> dict[str, float | None]:
    """Each published agent's value on ``game`` at ``frames`` (linear between the read points;
    ``None`` outside 0.1M-5M frames or next to a point another curve hides)."""
    if game not in MINATAR_PUBLISHED:
        raise ValueError(f"game must be one of {', '.join(MINATAR_PUBLISHED)}; got {game!r}")
    if isinstance(frames, bool) or not isinstance(frames, int) or frames < 0:
        raise ValueError(f"frames must be a non-negative int; got {frames!r}")
    out: dict[str, float | None] = {}
    for curve, values in MINATAR_PUBLISHED[game].items():
        if not FRAMES[0] <= frames <= FRAMES[-1]:
            out[curve] = None
            continue
        i = min((frames - FRAMES[0]) // 100_000, len(FRAMES) - 2)
        lo, hi = values[i], values[i + 1]
        if lo is None or hi is None:
            out[curve] = lo if frames == FRAMES[i] else hi if frames == FRAMES[i + 1] else None
            continue
        w = (frames - FRAMES[i]) / 100_000
        out[curve] = round(lo + w * (hi - lo), 2)
    return out
