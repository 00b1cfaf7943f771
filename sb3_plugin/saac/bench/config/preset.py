"""One preset of the protocol as one object: its settings, where each comes from and why."""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any

PUBLISHED_NEG_LOG_VAR = 4.0
"""s = -log variance of the activation noise in the paper code's published runs, the presets'
``neg_log_var`` (the layers' default stays 6)."""
STUDY_RUNS = 5
"""Runs per model and env of the studies beyond the paper's own (the paper: 3), for power."""
QUICK_SCHEMES = ("map", "sample", "vote5")
"""Table 3's schemes but the vote over 50 (left out for time): MAP, one sample, a vote over 5."""


@dataclass(frozen=True)
class Preset:
    """A named starting point of ``saac.bench run`` (``--preset``); flags given on the command
    line override its settings.

    :param name: the name ``--preset`` and ``from_preset`` take.
    :param values: the settings it gives, by ``ProtocolConfig`` field; a field it does not name
        keeps ``ProtocolConfig``'s default, ours.
    :param sources: where each setting comes from, by field: the paper's text, its public code,
        another paper, an env's spec, or ours where they are silent (``python -m saac.bench
        presets`` prints them).
    :param summary: what it runs, in one short line (``python -m saac.bench presets`` lists them).
    :param doc: its rationale: what it runs, why these settings, and the numbers behind the
        choices that are ours (indented as a docstring; kept without the indentation).
    """

    name: str
    values: dict[str, Any]
    sources: dict[str, str] = field(default_factory=dict)
    doc: str = ""
    summary: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "doc", inspect.cleandoc(self.doc))


__all__ = ["PUBLISHED_NEG_LOG_VAR", "QUICK_SCHEMES", "STUDY_RUNS", "Preset"]
