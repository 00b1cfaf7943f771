"""Action distributions of saac's policies: SB3's, with torch's argument checks left out where they
cost a training step its time and check nothing the network can get wrong.

torch validates a ``Categorical``'s logits when it is built and every action given to ``log_prob``
(``validate_args``, on by default). A policy builds one per acting step and one per update from its
own head's logits, so the checks are pure overhead there: about a tenth of an SA3C training step
on MinAtar (``benchmarks/minatar_throughput.py``, the "checked" row). The values (``log_prob``,
``entropy``, samples from torch's generator) are the same as SB3's bit for bit. A network that
diverges to NaN logits still raises when it acts: ``torch.multinomial`` refuses NaN probabilities.
"""

from __future__ import annotations

import torch
from stable_baselines3.common.distributions import CategoricalDistribution, Distribution
from torch.distributions import Categorical


class UncheckedCategoricalDistribution(CategoricalDistribution):
    """SB3's categorical action distribution, ``pi(a | s) = softmax(logits)_a``, its torch
    ``Categorical`` built with ``validate_args=False``: the same values as SB3's, without the
    per-call checks of the logits and of the actions given to ``log_prob``."""

    def proba_distribution(self, action_logits: torch.Tensor) -> UncheckedCategoricalDistribution:
        self.distribution = Categorical(logits=action_logits, validate_args=False)
        return self


def unchecked(dist: Distribution) -> Distribution:
    """``dist`` with the categorical case replaced by :class:`UncheckedCategoricalDistribution`
    (the same ``action_dim``); every other distribution as it is."""
    if type(dist) is CategoricalDistribution:
        return UncheckedCategoricalDistribution(dist.action_dim)
    return dist
