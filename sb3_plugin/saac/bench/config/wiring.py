"""How a protocol config reaches a model's policy: the features extractors a config may name
(:data:`TRUNKS`) and the policy settings each model trains with (:func:`policy_kwargs_of`)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from saac.bench.config.schema import ProtocolConfig
from saac.bench.models import ModelSpec, variant_of
from saac.policies.layers import SA_WIDTH
from saac.policies.minatar import MinAtarConvTrunk, MinAtarTrunk
from saac.policies.trunks import PaperConvTrunk

TRUNKS: dict[str, type] = {"paper": PaperConvTrunk, "minatar": MinAtarTrunk, "minatar_conv": MinAtarConvTrunk}
"""Features extractors a config may name (``trunk``)."""

WIDTH_NAMES = (SA_WIDTH, "head_dim", "latent_dim")
"""The policy keywords for the SA layer's width: the one name and the old ones it stands for."""


def policy_kwargs_of(cfg: ProtocolConfig, spec: ModelSpec, env_id: str) -> dict[str, Any]:
    """The policy settings a model trains with on ``env_id``: its variant's, the protocol's
    common ones, then the model's own (``model_policy_kwargs``), which win.

    The protocol's ``head_dim`` (its name in committed results folders) is the SA layer's width,
    given as the policy keyword ``sa_width``, to the A3C-LSTM, A2C / PPO and ACER models; the DDPG
    actor's and the Q-network's SA layer is their ``net_arch[-1]`` (the protocol's ``net_arch``).
    A width the model's own settings give, under any of its names, wins over it."""
    kw: dict[str, Any] = dict(spec.policy_kwargs)
    if cfg.neg_log_var is not None and spec.stochastic_activation:
        kw["neg_log_var"] = cfg.neg_log_var
    own = cfg.model_policy_kwargs.get(spec.name, {})
    if not spec.ddpg_family and not spec.value_based and not any(k in own for k in WIDTH_NAMES):
        kw[SA_WIDTH] = cfg.head_dim
    if spec.recurrent:
        kw.update(lstm_hidden_size=cfg.lstm_hidden_size)
        if cfg.lstm_init != "xavier":  # given only when not the policy's default: the defaults' kwargs stay as they were
            kw["lstm_init"] = cfg.lstm_init
        if cfg.prob_clamp is not None:
            kw["prob_clamp"] = cfg.prob_clamp
    if cfg.net_arch is not None:
        kw["net_arch"] = list(cfg.net_arch)
    trunk = cfg.trunk_of(env_id)
    if trunk is not None:
        kw["features_extractor_class"] = TRUNKS[trunk]
    kw.update(own)
    return kw


def _check_policy(cfg: ProtocolConfig, spec: ModelSpec, env_id: str, env: gym.Env) -> None:
    """Builds the policy of a model with its own settings once, so that a setting it does not
    take fails here, naming model_policy_kwargs."""
    variant = variant_of(spec)
    try:
        kwargs = {**variant.policy_kwargs, **policy_kwargs_of(cfg, spec, env_id)}
        variant.policy(env.observation_space, env.action_space, lambda _: 1e-3, **kwargs)
    except (TypeError, ValueError) as e:
        raise ValueError(
            f"model_policy_kwargs[{spec.name!r}] = {cfg.model_policy_kwargs[spec.name]!r} do not fit {spec.policy!r} on {env_id!r}: {e}"
        ) from None


__all__ = ["TRUNKS", "policy_kwargs_of"]
