"""Evaluation (paper section 5.2): inference schemes over sampled activations and the value
variance (``inference``), evaluation episodes and probes (``episodes``), the protocol's seeds
(``seeds``) and its Best / Avg statistics (``stats``), the spread of a DDPG-family model's
behaviour actions (``exploration``)."""

from saac.eval.episodes import Probe, Scheme, inference_scheme, parse_scheme, play, probe
from saac.eval.exploration import behaviour_action_std
from saac.eval.inference import (
    INFERENCE_MODES,
    QSamplingPolicy,
    SamplingPolicy,
    mean_weights,
    sampled_heads,
    sampled_values,
    value_variance,
    vote,
)
from saac.eval.seeds import SeedPlan
from saac.eval.stats import BestAvg, best_and_avg, mean_std, median_iqr

__all__ = [
    "INFERENCE_MODES",
    "BestAvg",
    "Probe",
    "QSamplingPolicy",
    "SamplingPolicy",
    "Scheme",
    "SeedPlan",
    "behaviour_action_std",
    "best_and_avg",
    "inference_scheme",
    "mean_std",
    "mean_weights",
    "sampled_heads",
    "sampled_values",
    "median_iqr",
    "parse_scheme",
    "play",
    "probe",
    "value_variance",
    "vote",
]
