"""Command-line arguments from dataclasses, for the protocol CLI, the demo and the benchmarks."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import itertools
import json
import textwrap
import types
import typing
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def field_docs(cls: type) -> dict[str, str]:
    """The docstring line under each field of a dataclass (``x: int = 1`` then ``\"\"\"doc\"\"\"``)."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):
        return {}
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    docs = {}
    for a, b in itertools.pairwise(body):
        if (
            isinstance(a, ast.AnnAssign)
            and isinstance(a.target, ast.Name)
            and isinstance(b, ast.Expr)
            and isinstance(b.value, ast.Constant)
            and isinstance(b.value.value, str)
        ):
            docs[a.target.id] = b.value.value.strip()
    return docs


def _converter(hint: Any, name: str) -> Any:
    """A string -> value function for a field's type: ``none`` for Optional, commas for lists,
    JSON for dicts."""
    args = typing.get_args(hint)
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType) and type(None) in args:
        inner = _converter(next(a for a in args if a is not type(None)), name)
        return lambda s: None if s.lower() == "none" else inner(s)
    if origin is list:
        item = args[0] if args else str
        return lambda s: [item(x.strip()) for x in s.split(",") if x.strip()]
    if origin is dict or hint is dict:

        def parse_json(s: str) -> dict[str, Any]:
            v = json.loads(s)
            if not isinstance(v, dict):
                raise argparse.ArgumentTypeError(f"--{name} takes a JSON object, got {s!r}")
            return v

        return parse_json
    return hint


def add_dataclass_arguments(parser: argparse._ActionsContainer, cls: type, defaults: dict[str, Any] | None = None,
                            suppress: bool = False, aliases: dict[str, list[str]] | None = None,
                            only: Callable[[dataclasses.Field[Any]], bool] | None = None) -> None:  # fmt: skip
    """``--field-name value`` for every field of ``cls`` on ``parser`` (an ``ArgumentParser`` or one
    of its argument groups), typed by its annotation; the help is the field's docstring. ``suppress`` leaves ungiven flags out of the namespace (for presets); ``only`` picks the fields."""
    hints = typing.get_type_hints(cls)
    docs = field_docs(cls)
    for f in dataclasses.fields(cls):
        if only is not None and not only(f):
            continue
        if defaults is not None and f.name in defaults:
            default = defaults[f.name]
        elif f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            raise TypeError(f"{cls.__name__}.{f.name} needs a default: every field becomes an optional flag")
        shown = (
            json.dumps(default)
            if isinstance(default, dict)
            else (",".join(map(str, default)) if isinstance(default, list) else default)
        )
        flags = [f"--{f.name.replace('_', '-')}", *((aliases or {}).get(f.name, []))]
        kw: dict[str, Any] = dict(help=f"{docs.get(f.name, '')} (default: {shown})", dest=f.name)
        kw["default"] = argparse.SUPPRESS if suppress else default
        if hints[f.name] is bool:
            parser.add_argument(*flags, action=argparse.BooleanOptionalAction, **kw)
        else:
            parser.add_argument(*flags, type=_converter(hints[f.name], f.name), metavar=f.name.upper(), **kw)


def parse_dataclass_args(cls: type[T], description: str, argv: list[str] | None = None) -> T:
    """Parses ``argv`` into an instance of the dataclass ``cls``."""
    parser = argparse.ArgumentParser(description=description)
    add_dataclass_arguments(parser, cls)
    return cls(**vars(parser.parse_args(argv)))
