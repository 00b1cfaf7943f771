"""One way to choose a variant in every family: each algorithm class holds a :class:`Variants`
table, and its ``policy`` argument (SB3's slot) takes a variant's name from it.

The naming rule: the paper's name where it has one (A3C-LSTM, SA3C, FSA3C, HPA3C, NN-A3C,
DDPG, SDDPG, PN-DDPG, ACER, SACER, NN-ACER); otherwise a prefix and the algorithm: ``SA-``
(half stochastic units, the SA layer), ``FSA-`` (fully stochastic), ``HP-`` (learned variance
with a hierarchical prior), ``NN-`` (NoisyNet), ``PN-`` (parameter noise), ``Dropout-``
(dropout units), ``Greedy-`` (no exploration of its own), and the bare algorithm name for the
deterministic twin (the same shapes, ``z = mu``). Names match case-insensitively; an unknown
name is refused with the family's names, the closest first.
"""

from __future__ import annotations

import difflib
import inspect
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Variant:
    """One variant of a family.

    :param name: its name (the naming rule above).
    :param policy: the policy class that builds it.
    :param policy_kwargs: the policy settings that make it this variant (fixed: a user's
        ``policy_kwargs`` may not set them to something else).
    :param algo_kwargs: the algorithm settings that make it this variant (fixed the same way).
    :param stochastic_activation: it samples activations (MAP, sampled and voted inference,
        the value variance and the probes apply).
    :param summary: one line for the docs' tables and ``python -m saac.bench models``.
    """

    name: str
    policy: type
    policy_kwargs: Mapping[str, Any] = field(default_factory=dict)
    algo_kwargs: Mapping[str, Any] = field(default_factory=dict)
    stochastic_activation: bool = False
    summary: str = ""


class Variants(Sequence[Variant]):
    """A family's variants in order, looked up by name case-insensitively."""

    def __init__(self, family: str, variants: Sequence[Variant]) -> None:
        self.family = family
        self._variants = tuple(variants)
        self._by_key = {v.name.casefold(): v for v in self._variants}
        if len(self._by_key) != len(self._variants):
            raise ValueError(f"{family}: two variants share a name (case-insensitively)")

    def __len__(self) -> int:
        return len(self._variants)

    def __getitem__(self, i: Any) -> Any:
        return self._variants[i]

    def __iter__(self) -> Iterator[Variant]:
        return iter(self._variants)

    def __repr__(self) -> str:
        return f"Variants({self.family!r}, {list(self.names)})"

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self._variants)

    def find(self, name: str) -> Variant | None:
        """The variant called ``name`` (any case), or None."""
        return self._by_key.get(name.casefold()) if isinstance(name, str) else None

    def get(self, name: str, *, also: Sequence[str] = (), what: str = "policy") -> Variant:
        """The variant called ``name``; otherwise a ValueError naming ``what``, listing the
        variants (and the other names ``also`` accepted), the closest first."""
        found = self.find(name)
        if found is not None:
            return found
        raise ValueError(unknown_name(what, name, [*self.names, *also], self.family))


def unknown_name(what: str, name: Any, allowed: Sequence[str], family: str = "") -> str:
    """The message for an unknown name: the allowed names, the closest to ``name`` first."""
    key = name.casefold() if isinstance(name, str) else ""
    folded = {a.casefold(): a for a in allowed}
    close = [folded[c] for c in difflib.get_close_matches(key, list(folded), n=len(folded), cutoff=0.0)] if key else []
    ordered = close + [a for a in allowed if a not in close]
    hint = (
        f"; did you mean {ordered[0]!r}?"
        if key and close and difflib.SequenceMatcher(None, key, close[0].casefold()).ratio() >= 0.6
        else ""
    )
    where = f" of {family}" if family else ""
    return f"{what} must be a variant name{where} or a policy class: one of {ordered}, got {name!r}{hint}"


def accepted_settings(cls: type) -> set[str] | None:
    """The keyword arguments ``cls(...)`` accepts, following ``**kwargs`` up the MRO to the
    first ``__init__`` without them; None when that chain cannot be read."""
    names: set[str] = set()
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        try:
            params = inspect.signature(init).parameters.values()
        except (TypeError, ValueError):
            return None
        names |= {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name != "self"}
        if not any(p.kind is p.VAR_KEYWORD for p in params):
            return names
        if klass.__module__.startswith("torch"):
            return None  # nn.Module's own: nothing we can check
    return names


def resolve(
    variants: Variants,
    policy: Any,
    policy_kwargs: Mapping[str, Any] | None,
    algo_kwargs: dict[str, Any],
    *,
    others: Mapping[str, type] = {},
    base: type | None = None,
) -> tuple[Any, dict[str, Any] | None, Variant | None]:
    """An algorithm's ``policy`` argument made concrete: a variant name becomes its policy class
    with its fixed ``policy_kwargs`` (and its fixed ``algo_kwargs`` set in ``algo_kwargs``, in
    place); a name of ``others`` (SB3's aliases, the policy classes' names) or a ``base``
    subclass passes as it is. Returns ``(policy, policy_kwargs, variant or None)``. A fixed
    setting given another value, a setting the policy class does not take, or an unknown name
    raises ValueError naming it."""
    if isinstance(policy, str):
        if policy in others:
            return policy, None if policy_kwargs is None else dict(policy_kwargs), None
        variant = variants.get(policy, also=list(others))
        given = dict(policy_kwargs or {})
        for key, value in variant.policy_kwargs.items():
            if key in given and given[key] != value:
                raise ValueError(
                    f"policy_kwargs[{key!r}] = {given[key]!r} contradicts the variant {variant.name!r}, which is "
                    f"{key}={value!r}; choose the variant with that setting instead (one of {list(variants.names)})"
                )
        for key, value in variant.algo_kwargs.items():
            if key in algo_kwargs and algo_kwargs[key] != value:
                raise ValueError(f"{key}={algo_kwargs[key]!r} contradicts the variant {variant.name!r}, which is {key}={value!r}")
            algo_kwargs[key] = value
        merged = {**variant.policy_kwargs, **given}
        check_policy_kwargs(variant.policy, merged, variant.name)
        return variant.policy, merged, variant
    if isinstance(policy, type) and (base is None or issubclass(policy, base)):
        return policy, None if policy_kwargs is None else dict(policy_kwargs), None
    raise ValueError(unknown_name("policy", policy, [*variants.names, *others], variants.family))


def check_policy_kwargs(cls: type, policy_kwargs: Mapping[str, Any], label: str) -> None:
    """Refuses a ``policy_kwargs`` key that ``cls`` does not take, naming the ones it does."""
    accepted = accepted_settings(cls)
    if accepted is None:
        return
    accepted -= {"observation_space", "action_space", "lr_schedule"}
    unknown = sorted(k for k in policy_kwargs if k not in accepted)
    if unknown:
        raise ValueError(
            f"policy_kwargs {unknown} are not settings of {label!r} ({cls.__name__}); its settings: {sorted(accepted)}"
        )


def variant_of(policy: Any, variants: Variants) -> Variant | None:
    """The variant a ``policy`` argument names, or None (a class, an SB3 alias)."""
    return variants.find(policy) if isinstance(policy, str) else None


__all__ = ["Variant", "Variants", "accepted_settings", "check_policy_kwargs", "resolve", "unknown_name", "variant_of"]
