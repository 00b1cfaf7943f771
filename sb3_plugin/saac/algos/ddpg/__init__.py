"""``saac.DDPG``: SB3's DDPG with the SDDPG, DDPG and PN-DDPG variants (paper section 4.2)."""

from saac.algos.ddpg.ddpg import DDPG, BehaviourActorMixin
from saac.algos.ddpg.param_noise import ParamNoiseMixin
from saac.policies.ddpg import DDPG_VARIANTS

__all__ = ["DDPG", "DDPG_VARIANTS", "BehaviourActorMixin", "ParamNoiseMixin"]
