"""``saac.A2C``: SB3's A2C with noise replay."""

from saac.algos.a2c.a2c import A2C

__all__ = ["A2C"]
