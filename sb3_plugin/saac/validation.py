"""The argument checks every public entry point uses: each error names the parameter and the
values it allows, so a wrong setting fails the same way wherever it is given."""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, TypeVar

T = TypeVar("T")


def integer(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """An int (not a bool) in ``[low, high]``."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if ok and ((low is not None and value < low) or (high is not None and value > high)):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be {_int_range(low, high)}, got {value!r}")
    return int(value)


def optional_integer(name: str, value: Any, low: int | None = None, high: int | None = None) -> int | None:
    """None, or an int in ``[low, high]``."""
    if value is None:
        return None
    try:
        return integer(name, value, low, high)
    except ValueError:
        raise ValueError(f"{name} must be None or {_int_range(low, high)}, got {value!r}") from None


def _int_range(low: int | None, high: int | None) -> str:
    if low is not None and high is not None:
        return f"an int in [{low}, {high}]"
    if low is not None:
        return f"an int >= {low}"
    if high is not None:
        return f"an int <= {high}"
    return "an int"


def number(name: str, value: Any, low: float | None = None, *, low_open: bool = False, high: float | None = None) -> float:
    """A finite real number (not a bool) with ``value >= low`` (``> low`` if ``low_open``) and ``<= high``."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(float(value))
    if ok and low is not None:
        ok = float(value) > low if low_open else float(value) >= low
    if ok and high is not None:
        ok = float(value) <= high
    if not ok:
        bounds = []
        if low is not None:
            bounds.append(f"{'>' if low_open else '>='} {low:g}")
        if high is not None:
            bounds.append(f"<= {high:g}")
        rng = f" {' and '.join(bounds)}" if bounds else ""
        raise ValueError(f"{name} must be a finite number{rng}, got {value!r}")
    return float(value)


def probability(name: str, value: Any) -> float:
    """A number in ``[0, 1]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0.0 <= float(value) <= 1.0:
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")
    return float(value)


def boolean(name: str, value: Any) -> bool:
    """``True`` or ``False`` (numpy bools too); strings such as ``'yes'`` and ints are refused."""
    if not isinstance(value, (bool, _np_bool())):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _np_bool() -> type:
    import numpy as np

    return np.bool_


def choice(name: str, value: Any, allowed: Iterable[T]) -> T:
    """One of ``allowed`` (compared with ``==``, unhashable values refused cleanly)."""
    options = tuple(allowed)
    for option in options:
        try:
            if type(value) is type(option) and value == option:
                return option
        except Exception:  # noqa: BLE001 - a value that cannot be compared is simply not allowed
            continue
    raise ValueError(f"{name} must be one of {options}, got {value!r}")


def int_list(name: str, value: Any, low: int = 1) -> list[int]:
    """A list or tuple of ints, each ``>= low``."""
    if not isinstance(value, (list, tuple)) or not all(
        isinstance(v, numbers.Integral) and not isinstance(v, bool) and int(v) >= low for v in value
    ):
        raise ValueError(f"{name} must be a list of ints >= {low}, got {value!r}")
    return [int(v) for v in value]


def names(name: str, values: Sequence[Any], allowed: Iterable[str]) -> list[str]:
    """A non-empty list of names, each one of ``allowed``, no repeats."""
    options = tuple(allowed)
    if isinstance(values, str) or not isinstance(values, (list, tuple)) or not values:
        raise ValueError(f"{name} must be a non-empty list of names from {options}, got {values!r}")
    out = [choice(name, v, options) for v in values]
    if len(set(out)) != len(out):
        raise ValueError(f"{name} must not repeat a name, got {values!r}")
    return out


def policy_class(value: Any, aliases: Mapping[str, type], base: type) -> type:
    """An algorithm's ``policy``: one of its alias names, or a subclass of ``base``."""
    if isinstance(value, str) and value in aliases:
        return aliases[value]
    if isinstance(value, type) and issubclass(value, base):
        return value
    raise ValueError(f"policy must be one of {tuple(aliases)} or a {base.__name__} subclass, got {value!r}")


def applies(name: str, value: Any, default: Any, when: bool, to: str) -> None:
    """Refuses a setting given (other than its default) where it does not apply: ``when`` says
    whether it applies, ``to`` names what it applies to."""
    if not when and value != default:
        raise ValueError(f"{name}={value!r} does not apply here: it is a setting of {to} only; leave it out")


__all__ = [
    "applies",
    "boolean",
    "choice",
    "int_list",
    "integer",
    "names",
    "number",
    "optional_integer",
    "policy_class",
    "probability",
]
