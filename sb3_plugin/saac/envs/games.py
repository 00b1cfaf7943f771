"""Per-game facts of the paper's Atari pipeline (section 5.1): crop rows and fixed statistics.

One place for them; everything else imports from here. Crops are the reference A3C-LSTM
configs' ``(c1, c2)``: the play region is ``frame[c1 : c2 + 160, :160]`` of the 210x160 screen.
"""

from __future__ import annotations

from dataclasses import dataclass

SCREEN_SHAPE: tuple[int, int] = (210, 160)
"""ALE's screen, rows x columns."""

PLAY_HEIGHT = 160
"""Rows in the paper's crop window (``c2 + 160 - c1`` with ``c1 == c2``)."""

DEFAULT_CROP: tuple[int, int] = (34, 34)
"""``(c1, c2)`` for games without a row of their own (Freeway among them)."""


@dataclass(frozen=True)
class GameFacts:
    """Crop ``(c1, c2)`` and, where the paper's code fixed them, per-channel RGB mean/std."""

    crop: tuple[int, int] = DEFAULT_CROP
    mean: tuple[float, float, float] | None = None
    std: tuple[float, float, float] | None = None

    @property
    def rows(self) -> tuple[int, int]:
        """The crop as a row range ``[top, bottom)`` of the 210-row screen."""
        c1, c2 = self.crop
        return c1, c2 + PLAY_HEIGHT


GAMES: dict[str, GameFacts] = {
    "seaquest": GameFacts((30, 30), (0.25, 0.20, 0.31), (0.23, 0.22, 0.25)),
    "beam_rider": GameFacts((20, 20), (0.06, 0.05, 0.04), (0.15, 0.13, 0.10)),
    "qbert": GameFacts((12, 40), (0.15, 0.17, 0.10), (0.23, 0.27, 0.16)),
    "ms_pacman": GameFacts((2, 10)),
    "boxing": GameFacts((30, 30)),
    "breakout": GameFacts((34, 34)),
    "pong": GameFacts((34, 34)),
    "space_invaders": GameFacts((8, 36)),
}

PAPER_GAMES: tuple[str, ...] = ("seaquest", "beam_rider", "ms_pacman", "boxing", "breakout", "qbert", "freeway")
"""The seven games of the paper's Atari experiments (ALE ROM ids)."""

LUMA = (0.299, 0.587, 0.114)
"""RGB -> gray weights (OpenCV's), used to turn RGB statistics into gray ones."""


def facts(game: str) -> GameFacts:
    """The crop and statistics of ``game`` (an ALE ROM id), the default row if it has none."""
    return GAMES.get(game, GameFacts())
