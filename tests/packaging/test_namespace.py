"""The ``saac`` namespace is its ``__all__`` and its own submodules: no names leak in from its imports."""

from __future__ import annotations

import types

import saac


def test_every_public_name_is_in_all_or_a_saac_submodule():
    leaks = []
    for name in dir(saac):
        if name.startswith("_") or name in saac.__all__:
            continue
        value = getattr(saac, name)
        if not (isinstance(value, types.ModuleType) and value.__name__ == f"saac.{name}"):
            leaks.append(name)
    assert leaks == [], f"saac exposes names outside __all__ that are not its submodules: {leaks}"


def test_all_names_exist():
    assert [n for n in saac.__all__ if not hasattr(saac, n)] == []
    assert len(set(saac.__all__)) == len(saac.__all__)
