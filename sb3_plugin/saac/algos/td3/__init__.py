"""``saac.TD3``: SB3's TD3 with the SA-TD3, TD3 and PN-TD3 variants."""

from saac.algos.td3.td3 import TD3
from saac.policies.ddpg import TD3_VARIANTS

__all__ = ["TD3", "TD3_VARIANTS"]
