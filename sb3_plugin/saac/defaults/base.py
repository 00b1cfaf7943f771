"""The base of every named set of settings (``defaults=`` and the algorithms' signatures)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any


@dataclass(frozen=True)
class Hyperparams:
    """A frozen table of published settings (each set subclasses it, in a module of
    ``saac.defaults`` that names its source): :meth:`as_dict` gives every field;
    :meth:`fill` puts the set into an algorithm's keyword arguments where they are not given."""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def algorithm_kwargs(self) -> dict[str, Any]:
        """The algorithm's keyword arguments this set gives (none unless a subclass says)."""
        return {}

    def policy_kwargs(self) -> dict[str, Any]:
        """The policy's keyword arguments this set gives (none unless a subclass says)."""
        return {}

    def fill(self, kwargs: dict[str, Any]) -> dict[str, Any]:
        """``kwargs`` with this set's settings where they are not given; the given arguments and
        ``policy_kwargs`` entries win."""
        out = {**self.algorithm_kwargs(), **kwargs}
        out["policy_kwargs"] = {**self.policy_kwargs(), **(kwargs.get("policy_kwargs") or {})}
        return out


__all__ = ["Hyperparams"]
