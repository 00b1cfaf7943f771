"""What saac adds to SB3's on-policy algorithms: rollout noise stored and replayed."""

from __future__ import annotations

from typing import Any

from saac.algos.buffers import NoiseRolloutBuffer
from saac.policies import FullyStochasticActPolicy, NoisyNetPolicy, StochasticActPolicy

POLICY_ALIASES: dict[str, type] = {
    "StochasticActPolicy": StochasticActPolicy,
    "FullyStochasticActPolicy": FullyStochasticActPolicy,
    "NoisyNetPolicy": NoisyNetPolicy,
}


class NoiseReplayMixin:
    """Stores each transition's activation noise in the rollout buffer and pins it while
    ``train()`` recomputes log-probabilities and values, so they are those of the rollout.
    The policy's auxiliary loss (the HP layer's weighted KL) enters the gradient through
    ``evaluate_actions`` and is logged as ``train/aux_loss``."""

    rollout_buffer: Any
    policy: Any

    @staticmethod
    def _buffer_class(rollout_buffer_class: type | None) -> type:
        return NoiseRolloutBuffer if rollout_buffer_class is None else rollout_buffer_class

    def _setup_model(self) -> None:
        super()._setup_model()  # type: ignore[misc]
        if isinstance(self.rollout_buffer, NoiseRolloutBuffer):
            self.rollout_buffer.attach(self.policy)

    def train(self) -> None:
        try:
            super().train()  # type: ignore[misc]
        finally:
            if hasattr(self.policy, "unpin_noise"):
                self.policy.unpin_noise()
        aux = getattr(self.policy, "last_aux_loss", None)
        if aux is not None:
            self.logger.record("train/aux_loss", float(aux))  # type: ignore[attr-defined]
