"""``saac.QRDQN``: sb3-contrib's QR-DQN with SA-QRDQN, NN-QRDQN and QRDQN."""

from saac.algos.qrdqn.qrdqn import QRDQN
from saac.policies.dqn import QRDQN_VARIANTS

__all__ = ["QRDQN", "QRDQN_VARIANTS"]
