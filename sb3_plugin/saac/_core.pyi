"""Type stubs for the native extension ``saac._core`` (Rust, pyo3).

Errors: a bad argument, shape or an unlearned palette colour raises ``ValueError``; a libtorch
failure ``RuntimeError``; a non-tensor where a tensor is expected ``TypeError``; an exception
raised by the ALE object inside ``AtariCore`` propagates unchanged.
"""

from typing import Any, Self, TypeAlias, final

import numpy as np
import numpy.typing as npt
import torch

__all__ = [
    "SkipSampler",
    "FramePreprocessor",
    "Normalizer",
    "ActionTable",
    "Palette",
    "AtariCore",
    "minatar_games",
    "MinAtarCore",
    "MinAtarVecCore",
    "gaussian_activation",
    "stochastic_activation",
    "hierarchical_prior",
    "noisy_linear",
    "noisy_noise",
    "noisy_noise_",
    "bernoulli_dropout",
    "crelu",
    "rmsprop_step",
]

# (x_w, x_b, mu_w, mu_b, logvar_w, logvar_b, prior_w, prior_b): the weight and bias of the x,
# mu, log-variance and prior-mean layers of ``hierarchical_prior``, in this order.
_HierarchicalPriorWeights: TypeAlias = tuple[
    torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor
]

@final
class SkipSampler:
    """Per-step frame skip k ~ U{low..high} (inclusive), from an explicit seed."""

    def __new__(cls, low: int, high: int, seed: int) -> Self:
        """``1 <= low <= high``; ``low == high`` is a fixed skip. Raises ValueError otherwise."""
    def sample(self) -> int:
        """Draw the next skip."""
    def reseed(self, seed: int) -> None:
        """Restart the draws from ``seed``."""
    @property
    def bounds(self) -> tuple[int, int]:
        """``(low, high)``."""

@final
class FramePreprocessor:
    """Crop + INTER_AREA resize + normalise of (H, W, 3) uint8 frames into float32 CHW."""

    def __new__(
        cls,
        in_shape: tuple[int, int],
        crop: tuple[int, int, int, int],
        size: tuple[int, int],
        color: str = "rgb",
        normalize: str = "none",
        mean: list[float] | None = None,
        std: list[float] | None = None,
        alpha: float = 0.9999,
    ) -> Self:
        """``crop`` is (top, bottom, left, right) in source pixels, ``size`` (height, width) of the
        output; ``color`` 'rgb' or 'gray'; ``normalize`` 'none', 'fixed' (needs ``mean`` and ``std``,
        one value per channel) or 'running' (EMA weight ``alpha``)."""
    def __call__(self, frame: npt.NDArray[np.uint8]) -> npt.NDArray[np.float32]:
        """Process one RGB frame of shape ``in_shape + (3,)``; the GIL is released meanwhile."""
    def process_indexed(self, indices: npt.NDArray[np.uint8], palette: Palette) -> npt.NDArray[np.float32]:
        """Process one frame of palette indices (shape ``in_shape``) coloured through ``palette``."""
    @property
    def running_stats(self) -> tuple[float, float, int] | None:
        """The running normaliser's (mean, std, count) before bias correction, or None."""
    def reset_stats(self) -> None:
        """Forget the running normaliser's statistics."""

@final
class Palette:
    """Palette index -> RGB, learned from (getScreen, getScreenRGB) pairs of the same frame."""

    def __new__(cls) -> Self:
        """An empty palette (no index known)."""
    def learn(self, indices: npt.NDArray[np.uint8], rgb: npt.NDArray[np.uint8]) -> None:
        """Learn from indices (H, W) and the RGB screen (H, W, 3) of the same frame; raises
        ValueError if an index was seen with another colour."""
    def __contains__(self, key: int, /) -> bool:
        """Whether the colour of palette index ``key`` is known."""

@final
class Normalizer:
    """The paper code's observation normaliser for channel-first float32 in [0, 1]."""

    def __new__(
        cls, mode: str, channels: int, mean: list[float] | None = None, std: list[float] | None = None, alpha: float = 0.9999
    ) -> Self:
        """``mode`` 'none', 'fixed' (per-channel ``mean`` and ``std``) or 'running' (EMA weight ``alpha``)."""
    def __call__(self, obs: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """A normalised copy of ``obs`` (``channels`` leading planes)."""
    @property
    def running_stats(self) -> tuple[float, float, int] | None:
        """The running normaliser's (mean, std, count) before bias correction, or None."""
    def reset_stats(self) -> None:
        """Forget the running statistics."""

@final
class ActionTable:
    """Discrete index -> continuous action rows, checked against bounds."""

    def __new__(cls, values: npt.NDArray[np.float32], low: list[float], high: list[float]) -> Self:
        """Rows of ``values`` (n, dim), each component within ``[low, high]``."""
    @staticmethod
    def car_racing() -> ActionTable:
        """The default CarRacing table, rows [steer, gas, brake]."""
    @staticmethod
    def car_racing_names() -> list[str]:
        """Names of the default CarRacing actions, in table order."""
    @staticmethod
    def car_racing_bounds() -> tuple[list[float], list[float]]:
        """CarRacing's action bounds ``(low, high)``."""
    def __len__(self) -> int:
        """Number of actions."""
    def __getitem__(self, key: int, /) -> npt.NDArray[np.float32]:
        """The continuous action of discrete action ``key``."""
    @property
    def values(self) -> npt.NDArray[np.float32]:
        """The whole table, (n, dim)."""

@final
class AtariCore:
    """Stochastic frame skip + fused preprocessing over an ale-py ALEInterface, one call per step.

    Grabs palette indices and colours them inside the kernel; colours are learned from
    ``getScreenRGB`` at every reset and whenever a new one appears.
    """

    def __new__(
        cls,
        ale: Any,
        actions: list[Any],
        frame_skip: tuple[int, int],
        max_pool: bool,
        preprocessor: FramePreprocessor,
        seed: int = 0,
    ) -> Self:
        """``ale`` an ``ALEInterface`` with a ROM loaded, ``actions`` its action set,
        ``frame_skip`` as for ``SkipSampler``; ``preprocessor`` (copied) processes every frame,
        its input shape the screen's."""
    def seed(self, seed: int) -> None:
        """Reseed the frame-skip RNG."""
    def observe(self) -> npt.NDArray[np.float32]:
        """Observation of the current screen (after a reset); checks the palette against RGB."""
    def step(self, action: int) -> tuple[npt.NDArray[np.float32], float, bool, int, int]:
        """One agent step: (observation, reward, game_over, skip drawn, frames emulated)."""
    @property
    def running_stats(self) -> tuple[float, float, int] | None:
        """The running normaliser's (mean, std, count) before bias correction, or None."""
    def reset_stats(self) -> None:
        """Forget the running normaliser's statistics."""

def minatar_games() -> list[tuple[str, int, list[int]]]:
    """The native MinAtar games, in saac's order: (name, observation channels C, minimal action
    set as indices into the full set) each."""

@final
class MinAtarCore:
    """One MinAtar game (``minatar`` 1.0.15's rules) with the package's ``Environment`` semantics:
    sticky actions and one generator, numpy's legacy ``RandomState`` seeded with ``seed``."""

    def __new__(cls, game: str, sticky_action_prob: float, difficulty_ramping: bool, seed: int) -> Self:
        """``game`` one of Asterix, Breakout, Freeway, Seaquest, SpaceInvaders; ``seed`` in [0, 2**32)."""
    def reset(self) -> None:
        """A new episode (the generator and the sticky action carry over)."""
    def act(self, action: int) -> tuple[int, bool]:
        """One step with an action of the full set (0..6): (reward, terminal)."""
    def state(self) -> npt.NDArray[np.float32]:
        """The state, float32 (C, 10, 10) in {0, 1}."""
    def difficulty_ramp(self) -> int | None:
        """The difficulty ramp's level; None for Breakout and Freeway."""
    @property
    def channels(self) -> int:
        """Observation channels C."""
    @property
    def minimal_action_set(self) -> list[int]:
        """The minimal action set, as indices into the full set."""

@final
class MinAtarVecCore:
    """``len(seeds)`` MinAtar games of one kind stepped in one call (the GIL released), with
    auto-reset, a step limit and the finished episodes' returns and lengths."""

    def __new__(
        cls,
        game: str,
        seeds: list[int],
        sticky_action_prob: float = 0.1,
        difficulty_ramping: bool = True,
        max_episode_steps: int | None = None,
    ) -> Self:
        """Env ``i`` is ``MinAtarCore(game, ..., seeds[i])`` after a reset."""
    @property
    def num_envs(self) -> int: ...
    @property
    def channels(self) -> int: ...
    def reset(self, seeds: list[int | None]) -> npt.NDArray[np.float32]:
        """Resets every env (None: its next episode; an int: a fresh env with that seed);
        returns the observations, (n, C, 10, 10)."""
    def observe(self) -> npt.NDArray[np.float32]:
        """The current observations, (n, C, 10, 10), without stepping."""
    def get_state(self) -> bytes:
        """Every env's state (its episode's generator before the reset, the sticky action then
        and the actions since) with the game and settings, for ``set_state``."""
    def set_state(self, state: bytes) -> None:
        """Restores what ``get_state`` returned on a vector of the same game, size and settings
        (ValueError naming ``state`` otherwise, and nothing changes)."""
    def step(
        self, actions: npt.NDArray[np.int64]
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float32],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        npt.NDArray[np.int64],
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.int64],
    ]:
        """One step of every env with one minimal-set index each: (obs, rewards, terminated,
        truncated) for all envs, then (indices, final observations, returns, lengths) of the
        envs whose episode ended (and which were reset)."""

def gaussian_activation(mu: torch.Tensor, sigma: float, eps: torch.Tensor | None = None) -> torch.Tensor:
    """z = mu + sigma * eps computed by libtorch through tch; autograd flows into mu."""

def stochastic_activation(
    h: torch.Tensor,
    w: torch.Tensor,
    b: torch.Tensor,
    z_features: int,
    sigma: float,
    mode: str,
    activation: str = "leaky_relu",
    eps: torch.Tensor | None = None,
    n_samples: int | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """SA layer (Algorithm 1): ``(act(cat[x, z]), eps)``. ``w``, ``b`` stack the x and mu layers,
    the last ``z_features`` outputs being mu; ``mode`` 'half' (SA3C), 'full' (FSA3C) or 'none';
    ``n_samples`` adds a leading sample axis."""

def hierarchical_prior(
    h: torch.Tensor,
    weights: _HierarchicalPriorWeights,
    z_prev: torch.Tensor,
    prior_logvar: float,
    logvar_range: tuple[float, float],
    crelu_prior: bool = False,
    activation: str = "leaky_relu",
    eps: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """HPA3C layer: ``(act(cat[x, z]), z, kl per sample, eps)``. ``weights`` is
    (x_w, x_b, mu_w, mu_b, logvar_w, logvar_b, prior_w, prior_b)."""

def noisy_linear(
    x: torch.Tensor,
    mu_w: torch.Tensor,
    sigma_w: torch.Tensor,
    mu_b: torch.Tensor,
    sigma_b: torch.Tensor,
    eps_w: torch.Tensor,
    eps_b: torch.Tensor,
) -> torch.Tensor:
    """NoisyNet's linear layer ``(mu_w + sigma_w * eps_w) x + mu_b + sigma_b * eps_b``."""

def noisy_noise(out_features: int, in_features: int, factorised: bool, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Fresh NoisyNet noise ``(eps_w, eps_b)`` for an (out, in) layer, dtype and device of ``like``."""

def noisy_noise_(eps_w: torch.Tensor, eps_b: torch.Tensor, factorised: bool) -> None:
    """New NoisyNet noise written into a layer's ``eps_w`` (out, in) and ``eps_b`` (out,), in
    place (their version counters move): independent N(0, 1), or factorised
    ``eps_w = f(e_out) f(e_in)^T``, ``eps_b = f(e_out)``, ``f(e) = sgn(e) sqrt|e|``; the values
    ``noisy_noise`` gives after the same seed."""

def bernoulli_dropout(x: torch.Tensor, p: float, mask: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Bernoulli dropout unit: ``(x * m / (1 - p), m)``, ``m ~ Bernoulli(1 - p)`` unless given."""

def crelu(x: torch.Tensor) -> torch.Tensor:
    """CReLU, ``cat[relu(x), relu(-x)]`` on the last dimension."""

def rmsprop_step(
    params: list[torch.Tensor],
    grads: list[torch.Tensor],
    square_avgs: list[torch.Tensor],
    grad_avgs: list[torch.Tensor],
    momentum_buffers: list[torch.Tensor],
    *,
    lr: float,
    alpha: float,
    eps: float,
    weight_decay: float,
    momentum: float,
    centered: bool,
    maximize: bool,
) -> None:
    """One fused RMSprop step over a parameter group, in place, as ``torch.optim.RMSprop`` computes it.

    ``grad_avgs`` is empty unless ``centered``, ``momentum_buffers`` unless ``momentum > 0``;
    every tensor a contiguous CPU float32/float64 tensor, no two sharing memory.
    """
