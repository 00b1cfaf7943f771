"""The building blocks every family's networks share: the SA layer's settings (:class:`SALayer`,
its width the policy keyword ``sa_width`` in every family), the MLP trunk, the LSTM cell with the
paper's initialisation, the ``net_arch`` check, and the default features extractor per kind of
observation (the paper's 3x80x80 frames, MinAtar's ``(C, 10, 10)`` frames, other images,
vectors)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
from gymnasium import spaces
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor, NatureCNN
from torch import nn

from saac import validation
from saac.nn import (
    ACTIVATIONS,
    STOCHASTIC_MODES,
    DropoutActivation,
    HierarchicalPriorActivation,
    StochasticActivation,
    sigma_from,
)
from saac.policies.minatar import MinAtarTrunk, is_minatar_frame
from saac.policies.trunks import PAPER_FRAME_SHAPE, PaperConvTrunk

SA_KINDS = (*STOCHASTIC_MODES, "hp", "dropout")
"""The kinds of shared activation layer (:attr:`SALayer.stochastic`): the Gaussian SA layer with
``"half"`` (SA: ``z`` noisy), ``"full"`` (FSA: ``x`` and ``z`` noisy) or ``"none"`` (``z = mu``)
noisy units, ``"hp"`` (HPA3C's learned variance) and ``"dropout"`` (the appendix's dropout units)."""

SA_WIDTH = "sa_width"
"""The one policy keyword for the SA layer's width in every family: the units of ``cat[x, z]``,
the activation the heads read (half of them ``z``)."""

SharedLayer = StochasticActivation | HierarchicalPriorActivation | DropoutActivation
"""The shared stochastic layers a policy can read its heads from."""


@dataclass(frozen=True)
class SALayer:
    """The settings of the stochastic-activation (SA) layer, one type for every family (paper
    section 4.1): ``x = W_x h + b_x``, ``z = W_mu h + b_mu + sigma * eps``, output
    ``act(cat[x, z])``, which the heads read.

    :param width: the units of ``cat[x, z]``, half of them ``z`` (the policy keyword
        ``sa_width``; each family's old name for it stays accepted: ``head_dim`` in the A3C-LSTM
        family, ``latent_dim`` in the A2C / PPO and ACER families, ``net_arch[-1]`` in the DDPG
        and DQN families, whose SA layer is their last hidden layer).
    :param stochastic: which units carry noise, or which kind of layer it is (:data:`SA_KINDS`).
    :param sigma: the noise std (HP: the prior's std); or ``neg_log_var``, the paper code's
        ``s = -log variance`` (sigma ``exp(-s / 2)``; default 6: sigma 0.0498). At most one of them.
    :param activation: the non-linearity on ``cat[x, z]`` (``saac.nn.ACTIVATIONS``; ``"crelu"``
        doubles the width the heads read).

    Each setting is checked here, naming it and the values it allows.
    """

    width: int = 512
    stochastic: str = "half"
    sigma: float | None = None
    neg_log_var: float | None = None
    activation: str = "leaky_relu"

    def __post_init__(self) -> None:
        validation.integer("width (the SA layer's units, the policy keyword sa_width)", self.width, low=2)
        validation.choice("stochastic", self.stochastic, SA_KINDS)
        sigma_from(self.sigma, self.neg_log_var)
        validation.choice("activation", self.activation, ACTIVATIONS)

    def build(self, in_features: int, *, dropout_rate: float = 0.1, crelu_prior: bool = False) -> SharedLayer:
        """The layer on inputs of ``in_features``, initialised from torch's generator: the
        Gaussian SA layer, HP's (its prior on ``CReLU(z_{t-1})`` if ``crelu_prior``) or the
        dropout units (rate ``dropout_rate``)."""
        if self.stochastic == "hp":
            return HierarchicalPriorActivation(
                in_features, self.width, self.sigma, self.neg_log_var, crelu_prior=crelu_prior, activation=self.activation
            )
        if self.stochastic == "dropout":
            return DropoutActivation(in_features, self.width, dropout_rate, self.activation)
        return StochasticActivation(in_features, self.width, self.stochastic, self.sigma, self.neg_log_var, self.activation)


def sa_width_of(sa_width: Any, default: int, **old_names: Any) -> int:
    """The SA layer's width from the one keyword ``sa_width`` or a family's old name for it
    (``head_dim=...``, ``latent_dim=...``, ``**{"net_arch[-1]": ...}``), ``default`` if none is
    given (None); each given one must be an int >= 2 (the error names it), and two given that
    disagree are a ValueError naming both."""
    given = {name: value for name, value in {SA_WIDTH: sa_width, **old_names}.items() if value is not None}
    for name, value in given.items():
        validation.integer(name if name == SA_WIDTH else f"{name} (the old name of {SA_WIDTH})", value, low=2)
    if len(set(given.values())) > 1:
        both = ", ".join(f"{name}={value!r}" for name, value in given.items())
        raise ValueError(
            f"{both} disagree: {SA_WIDTH} is the SA layer's width and {' / '.join(old_names)} its old name; give one of them"
        )
    return int(next(iter(given.values()), default))


def old_width_name(name: str) -> Any:
    """A read-only attribute for a policy class: its SA layer's width (``sa_width``) under the
    family's old name ``name``."""
    return property(lambda self: self.sa_width, doc=f"The SA layer's width under its old name {name} (``sa_width``).")


def mlp(
    width: int,
    net_arch: Sequence[int],
    activation_fn: type[nn.Module],
    *,
    layer_norm: bool = False,
    linear: Callable[[int, int], nn.Module] = nn.Linear,
) -> tuple[nn.Sequential, int]:
    """The hidden layers ``net_arch`` on inputs of ``width``: each a ``linear`` layer, a LayerNorm
    when ``layer_norm`` (Plappert et al.'s parameter-noise networks: before the non-linearity),
    then ``activation_fn``. Returns the stack and its output width. Modules are built (and so
    initialised, drawing from torch's generator) in layer order."""
    layers: list[nn.Module] = []
    for units in net_arch:
        layers += [linear(width, units), *([nn.LayerNorm(units)] if layer_norm else []), activation_fn()]
        width = units
    return nn.Sequential(*layers), width


def lstm_cell(input_size: int, hidden_size: int) -> nn.LSTMCell:
    """An ``LSTMCell`` initialised as the paper's code does: Glorot-uniform weights, zero biases."""
    cell = nn.LSTMCell(input_size, hidden_size)
    for name, p in cell.named_parameters():
        nn.init.zeros_(p) if "bias" in name else nn.init.xavier_uniform_(p)
    return cell


def net_arch_list(what: str, net_arch: Any, *, last: tuple[str, str] | None = None) -> list[int]:
    """``net_arch`` as a list of hidden widths, or a ValueError naming ``what`` it is (``net_arch
    (the actor's hidden widths)``); with ``last = (name, role)`` the list must end with a layer
    of width >= 2 that plays ``role`` (a stochastic layer), else a ValueError naming ``name``."""
    widths = validation.int_list(what, net_arch)
    if last is not None and (not widths or widths[-1] < 2):
        raise ValueError(f"{last[0]} must end with a hidden layer of width >= 2 ({last[1]}), got {net_arch!r}")
    return widths


def default_extractor(observation_space: gym.Space) -> tuple[type, dict[str, Any]]:
    """The paper's trunk for 3x80x80 frames, MinAtar's network (:class:`MinAtarTrunk`: its conv
    and 128 layer) for MinAtar's ``(C, 10, 10)`` frames, NatureCNN for other images (uint8, or
    float channel-first frames such as saac's preprocessed ones), flattening otherwise."""
    if isinstance(observation_space, spaces.Box) and tuple(observation_space.shape) == PAPER_FRAME_SHAPE:
        return PaperConvTrunk, {}
    if is_minatar_frame(observation_space):
        return MinAtarTrunk, {}
    if is_image_space(observation_space, check_channels=False):
        return NatureCNN, {}
    shape: tuple[int, ...] = getattr(observation_space, "shape", None) or ()
    if isinstance(observation_space, spaces.Box) and len(shape) == 3 and shape[0] <= 4 and min(shape[1:]) >= 36:
        return NatureCNN, {"normalized_image": True}
    return FlattenExtractor, {}


__all__ = [
    "SA_KINDS",
    "SA_WIDTH",
    "SALayer",
    "SharedLayer",
    "default_extractor",
    "lstm_cell",
    "mlp",
    "net_arch_list",
    "sa_width_of",
]
