"""TD3 as Fujimoto et al. 2018 ran it: ``saac.TD3(..., defaults="fujimoto")`` reads them from here.

Source: Fujimoto, van Hoof & Meger, "Addressing Function Approximation Error in Actor-Critic
Methods", ICML 2018: section 6.1 and Table 3 of its appendix (learning rates, optimizer, target
update rate, batch size, discount, exploration noise, the 400-300 networks, the target policy
smoothing and the policy delay); the purely random start of ``learning_starts`` steps is the
authors' code at publication (``start_timesteps`` 1e4).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from saac.defaults.base import Hyperparams


@dataclass(frozen=True)
class TD3Hyperparams(Hyperparams):
    """TD3's published settings: Adam with ``learning_rate`` for actor and critic, soft target
    updates ``tau``, minibatch ``batch_size``, replay ``buffer_size``, discount ``gamma``;
    ``learning_starts`` uniformly random steps first; 400-300 hidden layers (``net_arch``) in
    actor and critics; target policy smoothing with clipped Gaussian noise
    (``target_policy_noise``, ``target_noise_clip``); the actor and targets updated every
    ``policy_delay`` critic updates; exploration with Gaussian noise of std
    ``exploration_noise`` (``saac.TD3``'s default action noise)."""

    learning_rate: float = 1e-3
    tau: float = 5e-3
    batch_size: int = 100
    buffer_size: int = 1_000_000
    gamma: float = 0.99
    learning_starts: int = 10_000
    net_arch: tuple[int, ...] = (400, 300)
    target_policy_noise: float = 0.2
    target_noise_clip: float = 0.5
    policy_delay: int = 2
    exploration_noise: float = 0.1

    def algorithm_kwargs(self) -> dict[str, Any]:
        return dict(
            learning_rate=self.learning_rate, tau=self.tau, batch_size=self.batch_size, buffer_size=self.buffer_size,
            gamma=self.gamma, learning_starts=self.learning_starts, target_policy_noise=self.target_policy_noise,
            target_noise_clip=self.target_noise_clip, policy_delay=self.policy_delay,
        )  # fmt: skip

    def policy_kwargs(self) -> dict[str, Any]:
        return dict(net_arch=list(self.net_arch))

    def fill(self, kwargs: dict[str, Any]) -> dict[str, Any]:
        """As :meth:`Hyperparams.fill`; a given ``sa_width`` (the actor's SA layer, its last hidden
        layer) without a given ``net_arch`` replaces the actor's last width of this set's
        ``net_arch``, the critic's stay (as on the policy's own default)."""
        out = super().fill(kwargs)
        given = kwargs.get("policy_kwargs") or {}
        if given.get("sa_width") is not None and "net_arch" not in given:
            arch = list(self.net_arch)
            out["policy_kwargs"]["net_arch"] = {"pi": [*arch[:-1], given["sa_width"]], "qf": arch}
        return out


FUJIMOTO_TD3 = TD3Hyperparams()
"""Fujimoto et al.'s TD3 settings."""
TD3_DEFAULTS = ("sb3", "fujimoto")
"""``saac.TD3``'s ``defaults``: SB3's TD3 defaults, or :data:`FUJIMOTO_TD3`."""

__all__ = ["FUJIMOTO_TD3", "TD3_DEFAULTS", "TD3Hyperparams"]
