"""The building blocks every family's networks share: the MLP trunk, the LSTM cell with the
paper's initialisation, the ``net_arch`` check, and the default features extractor per kind of
observation (the paper's 3x80x80 frames, MinAtar's ``(C, 10, 10)`` frames, other images,
vectors)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
from gymnasium import spaces
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor, NatureCNN
from torch import nn

from saac import validation
from saac.policies.minatar import MinAtarTrunk, is_minatar_frame
from saac.policies.trunks import PAPER_FRAME_SHAPE, PaperConvTrunk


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


__all__ = ["default_extractor", "lstm_cell", "mlp", "net_arch_list"]
