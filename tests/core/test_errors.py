"""One error contract for the native core: each core error is one Python exception class, and an
exception raised by the emulator inside a native step comes out unchanged. A duck-typed ALE
drives `AtariCore` here, so the palette learn-and-retry path runs through the binding too."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from saac import _core


class EmulatorCrashed(Exception):
    pass


class FakeALE:
    """What `AtariCore` calls on an ALEInterface: 4x4 screens of palette index 2, and index 8 in
    the top-left pixel from frame 3 on (a colour the palette meets only later)."""

    COLOURS = np.zeros((256, 3), np.uint8)
    COLOURS[2] = (10, 20, 30)
    COLOURS[8] = (200, 100, 50)

    def __init__(self, fail_at: int | None = None) -> None:
        self.frame, self.fail_at, self.rgb_grabs = 0, fail_at, 0

    def indices(self) -> np.ndarray:
        screen = np.full((4, 4), 2, np.uint8)
        if self.frame >= 3:
            screen[0, 0] = 8
        return screen

    def act(self, action: int, paddle_strength: float = 1.0) -> float:
        if self.frame + 1 == self.fail_at:
            raise EmulatorCrashed(f"frame {self.frame + 1}")
        self.frame += 1
        return float(action)

    def game_over(self) -> bool:
        return False

    def getScreen(self, out: np.ndarray) -> None:
        out[...] = self.indices()

    def getScreenRGB(self, out: np.ndarray) -> None:
        self.rgb_grabs += 1
        out[...] = self.COLOURS[self.indices()]


def atari_core(ale: FakeALE) -> _core.AtariCore:
    return _core.AtariCore(ale, [0, 1], (2, 2), False, _core.FramePreprocessor((4, 4), (0, 4, 0, 4), (2, 2), "rgb", "none"))


def test_a_new_colour_is_learned_from_rgb_and_the_observation_matches_the_rgb_kernel():
    ale = FakeALE()
    core = atari_core(ale)
    core.observe()
    assert ale.rgb_grabs == 1  # the palette is checked against RGB at every reset
    obs, reward, over, skip, frames = core.step(1)
    assert (reward, over, skip, frames, ale.rgb_grabs) == (2.0, False, 2, 2, 1)
    obs, *_ = core.step(1)  # frame 4 shows index 8: learned, kernel retried
    assert ale.rgb_grabs == 2
    rgb = FakeALE.COLOURS[ale.indices()]
    np.testing.assert_array_equal(obs, _core.FramePreprocessor((4, 4), (0, 4, 0, 4), (2, 2))(rgb))
    assert obs[0, 0, 0] == pytest.approx((200 + 3 * 10) / 4 / 255)
    core.step(1)
    assert ale.rgb_grabs == 2  # learned once


def test_an_emulator_exception_passes_through_unchanged():
    core = atari_core(FakeALE(fail_at=2))
    core.observe()
    with pytest.raises(EmulatorCrashed, match="frame 2"):
        core.step(0)


def test_core_errors_map_to_one_exception_class_each():
    with pytest.raises(ValueError, match="invalid frame_skip"):  # InvalidArgument
        _core.SkipSampler(3, 2, 0)
    pre = _core.FramePreprocessor((4, 4), (0, 4, 0, 4), (2, 2))
    with pytest.raises(ValueError, match="palette has not learned"):  # UnknownColour
        pre.process_indexed(np.zeros((4, 4), np.uint8), _core.Palette())
    with pytest.raises(ValueError, match="invalid palette"):  # one index, two colours
        palette = _core.Palette()
        palette.learn(np.zeros((1, 2), np.uint8), np.array([[[1, 2, 3], [4, 5, 6]]], np.uint8))
    with pytest.raises(ValueError, match="invalid weights: 7 tensors"):
        _core.hierarchical_prior(torch.zeros(1, 2), (torch.zeros(1),) * 7, torch.zeros(1, 1), 0.0, (-1.0, 1.0))
    with pytest.raises(TypeError, match="invalid x_w"):  # not a tensor
        _core.hierarchical_prior(torch.zeros(1, 2), (None,) + (torch.zeros(1),) * 7, torch.zeros(1, 1), 0.0, (-1.0, 1.0))
    with pytest.raises(RuntimeError):  # Torch: libtorch refuses the shapes
        _core.noisy_linear(
            torch.zeros(4, 5), *(torch.zeros(3, 6),) * 2, *(torch.zeros(3),) * 2, torch.zeros(3, 6), torch.zeros(3)
        )
