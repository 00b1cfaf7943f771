"""The protocol's configuration: one schema with defaults (``schema``), the presets one module
per family (``a3c``, ``ddpg``, ``acer``, ``dqn``; each :class:`Preset` holds its settings, their
sources and its rationale together), the checks that run before any training starts
(``checks``) and how a config reaches each model's policy (``wiring``)."""

from __future__ import annotations

import dataclasses
from typing import Any

from saac import validation
from saac.bench.config.a3c import (
    A3C_PRESETS,
    MINATAR_IDS,
    MINATAR_STUDY_ENVS,
    MINATAR_STUDY_FRAMES,
    MINATAR_STUDY_LR,
    MINATAR_STUDY_T_MAX,
    MINATAR_STUDY_VAL_EVERY,
    STUDY_GAMES,
)
from saac.bench.config.acer import ACER_MINATAR_T5_VAL_EVERY, ACER_MINATAR_VAL_EVERY, ACER_PRESETS
from saac.bench.config.checks import _check_mapping as _check_mapping
from saac.bench.config.checks import check_env, validate
from saac.bench.config.ddpg import DDPG_PRESETS, EXPLORE_FRAMES, EXPLORE_LEARNING_STARTS, EXPLORE_SOLVE_AT
from saac.bench.config.dqn import DQN_PRESETS
from saac.bench.config.preset import Preset
from saac.bench.config.schema import ProtocolConfig, read_by
from saac.bench.config.wiring import TRUNKS, policy_kwargs_of
from saac.bench.config.wiring import _check_policy as _check_policy
from saac.bench.models import MODELS, settings_families
from saac.bench.models import ModelSpec as ModelSpec
from saac.bench.models import model_spec as model_spec
from saac.bench.models import variant_of as variant_of

PRESET_REGISTRY: dict[str, Preset] = {p.name: p for p in (*A3C_PRESETS, *DDPG_PRESETS, *ACER_PRESETS, *DQN_PRESETS)}
"""Every preset by name, the A3C family's first, then the DDPG, ACER and DQN families'."""

PRESET_FAMILIES: dict[str, str] = {
    p.name: family
    for family, presets in (("A3C", A3C_PRESETS), ("DDPG", DDPG_PRESETS), ("ACER", ACER_PRESETS), ("DQN", DQN_PRESETS))
    for p in presets
}
"""Every preset's family of models (A3C, DDPG, ACER or DQN), by name."""

PRESETS: dict[str, dict[str, Any]] = {name: p.values for name, p in PRESET_REGISTRY.items()}
"""Named starting points (each :class:`Preset`'s ``values``); flags given on the command line
override them. Why each preset has the settings it has: its ``doc``, beside its values in its
family's module."""

SOURCES: dict[str, dict[str, str]] = {name: p.sources for name, p in PRESET_REGISTRY.items() if p.sources}
"""Where each preset's settings come from (each :class:`Preset`'s ``sources``): the paper's text,
its public code, another paper, or ours where they are silent (``python -m saac.bench presets``
prints them). A setting a preset does not name keeps ``ProtocolConfig``'s default, ours."""


def preset_table(preset: str) -> list[tuple[str, Any, str]]:
    """``(setting, value, source)`` for every setting of ``preset``: the protocol's and those of
    its models' families (another family's setting only where the preset names it)."""
    validation.choice("preset", preset, sorted(PRESETS))
    cfg, given, sources = from_preset(preset), PRESETS[preset], SOURCES.get(preset, {})
    families = settings_families(cfg.models)
    rows = []
    for f in dataclasses.fields(ProtocolConfig):
        if not read_by(f.name, families) and f.name not in given and f.name not in sources:
            continue
        if f.name == "frames" and cfg.updates is not None:
            source = "unused (the budget is given in updates)"
        elif f.name in sources:
            source = sources[f.name]
        elif f.name in given:
            source = "ours (set by the preset)"
        else:
            source = "ours (ProtocolConfig's default)"
        rows.append((f.name, getattr(cfg, f.name), source))
    return rows


def preset_list() -> list[tuple[str, str, str, list[str]]]:
    """``(name, family, summary, envs)`` of every preset, one short row each (``python -m
    saac.bench presets``; ``preset_table`` has a preset's every setting)."""
    return [(name, PRESET_FAMILIES[name], p.summary, from_preset(name).envs) for name, p in PRESET_REGISTRY.items()]


def from_preset(preset: str = "short", **overrides: Any) -> ProtocolConfig:
    """The config of ``preset`` with ``overrides`` (``ProtocolConfig`` fields) over its settings."""
    validation.choice("preset", preset, sorted(PRESETS))
    unknown = set(overrides) - {f.name for f in dataclasses.fields(ProtocolConfig)}
    if unknown:
        raise ValueError(
            f"unknown protocol settings {sorted(unknown)}; known: {[f.name for f in dataclasses.fields(ProtocolConfig)]}"
        )
    values = {**PRESETS[preset], **overrides}
    if "envs" in overrides and "env_kwargs" not in overrides:
        values["env_kwargs"] = _preset_env_kwargs(preset, list(overrides["envs"]))
    return ProtocolConfig(**values)


def _preset_env_kwargs(preset: str, envs: list[str]) -> dict[str, Any]:
    """The ``env_kwargs`` that ``preset`` gives ``envs`` (envs given over the preset's own): its
    keywords when every env is one of its own, none when none is (they are its envs' keywords,
    not the others'); a mix of both is refused, naming where each setting came from, since
    ``env_kwargs`` apply to every env of a config."""
    own = ProtocolConfig(**PRESETS[preset])
    if not own.env_kwargs:
        return {}
    others = [e for e in envs if e not in own.envs]
    if not others:
        return dict(own.env_kwargs)
    mine = [e for e in envs if e in own.envs]
    if not mine:
        return {}
    raise ValueError(
        f"env_kwargs {own.env_kwargs!r} come from preset {preset!r}, for its envs {mine!r}; the envs {others!r} were given "
        f"(envs, --envs) and are not the preset's. env_kwargs apply to every env: give env_kwargs for all of them "
        f"(env_kwargs, --env-kwargs JSON), or run the preset's envs and the others in separate results folders"
    )


__all__ = [
    "MODELS",
    "PRESETS",
    "SOURCES",
    "TRUNKS",
    "ProtocolConfig",
    "preset_list",
    "preset_table",
    "check_env",
    "from_preset",
    "policy_kwargs_of",
    "validate",
    "PRESET_FAMILIES",
    "PRESET_REGISTRY",
    "Preset",
    # the studies' constants, defined beside their presets
    "ACER_MINATAR_T5_VAL_EVERY",
    "ACER_MINATAR_VAL_EVERY",
    "EXPLORE_FRAMES",
    "EXPLORE_LEARNING_STARTS",
    "EXPLORE_SOLVE_AT",
    "MINATAR_IDS",
    "MINATAR_STUDY_ENVS",
    "MINATAR_STUDY_FRAMES",
    "MINATAR_STUDY_LR",
    "MINATAR_STUDY_T_MAX",
    "MINATAR_STUDY_VAL_EVERY",
    "STUDY_GAMES",
]
