"""What every saac algorithm does with its ``policy`` argument (before the SB3 class in the
bases): a variant name of its family's table (``saac.registry``) becomes the variant's policy
class and fixed settings; SB3's aliases and policy classes pass as they are; the chosen
variant's name is kept (``variant_name``) and names the TensorBoard run."""

from __future__ import annotations

import inspect
from typing import Any, ClassVar

from saac.registry import Variants, resolve


def _default_log_name(cls: type) -> Any:
    """The ``tb_log_name`` default of the first ``learn`` up ``cls``'s MRO that has one (a wrapper
    around ``learn`` with ``*args, **kwargs`` is looked through); None if none has."""
    for klass in cls.__mro__:
        learn = klass.__dict__.get("learn")
        if learn is None:
            continue
        try:
            param = inspect.signature(learn).parameters.get("tb_log_name")
        except (TypeError, ValueError):
            continue
        if param is not None and param.default is not param.empty:
            return param.default
    return None


class VariantMixin:
    """The variant table of an algorithm and its ``policy`` argument's resolution."""

    variants: ClassVar[Variants]
    """The family's variants: the names ``policy`` takes besides ``policy_aliases``."""
    policy_aliases: ClassVar[dict[str, type]]
    VARIANTS: ClassVar[tuple[str, ...]]
    """The variants' names, from :attr:`variants`."""
    DEFAULTS_NOTE: ClassVar[str] = "none: SB3's defaults in the signature"
    """What fills the arguments not given, for a class without named ``defaults=`` sets."""
    variant_name: str | None = None
    """The variant chosen by name (None: a policy class or an SB3 alias was given)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "variants" in cls.__dict__:
            cls.VARIANTS = cls.variants.names

    @classmethod
    def choose_variant(cls, policy: Any, settings: dict[str, Any], base: type) -> Any:
        """``policy`` made concrete for SB3 (see ``saac.registry.resolve``): ``settings`` (the
        algorithm's keyword arguments) get the variant's fixed algorithm settings and its
        policy settings merged into ``policy_kwargs``; returns the policy and its variant name."""
        resolved, policy_kwargs, variant = resolve(
            cls.variants, policy, settings.get("policy_kwargs"), settings, others=cls.policy_aliases, base=base
        )
        if policy_kwargs is not None:
            settings["policy_kwargs"] = policy_kwargs
        return resolved, (variant.name if variant is not None else None)

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: Any = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> Any:
        """SB3's, with the TensorBoard run named after the variant (``SDDPG_1``) when ``learn``
        was left at its default name (the algorithm's)."""
        if self.variant_name is not None and tb_log_name == _default_log_name(type(self)):
            tb_log_name = self.variant_name
        return super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)  # type: ignore[misc]


def variants_table(classes: list[type]) -> str:
    """The Markdown table of the families: each algorithm class, its variants' names and its
    ``defaults=`` sets (the docs and the README carry it; a test keeps them equal)."""
    lines = ["| family | class | variant names (`policy`) | `defaults=` |", "|---|---|---|---|"]
    for cls in classes:
        sets = getattr(cls, "DEFAULT_SETS", None)
        shown = ", ".join(f'`"{n}"`' for n in sets) if sets else cls.DEFAULTS_NOTE  # type: ignore[attr-defined]
        names = ", ".join(v.name for v in cls.variants)  # type: ignore[attr-defined]
        lines.append(f"| {cls.variants.family} | `saac.{cls.__name__}` | {names} | {shown} |")  # type: ignore[attr-defined]
    return "\n".join(lines) + "\n"


__all__ = ["VariantMixin", "variants_table"]
