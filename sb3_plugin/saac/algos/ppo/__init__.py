"""``saac.PPO``: SB3's PPO with noise replay."""

from saac.algos.ppo.ppo import PPO

__all__ = ["PPO"]
