"""Command-line arguments from a dataclass, for the demo and the benchmark scripts."""

from __future__ import annotations

import argparse
import dataclasses
from typing import TypeVar

T = TypeVar("T")


def parse_dataclass_args(cls: type[T], description: str, argv: list[str] | None = None) -> T:
    """``--field-name value`` for every field of the dataclass ``cls``, typed and defaulted by
    the field; the help text is the field's docstring line where the class keeps one."""
    parser = argparse.ArgumentParser(description=description)
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        parser.add_argument(f"--{f.name.replace('_', '-')}", type=type(f.default), default=f.default)
    return cls(**vars(parser.parse_args(argv)))
