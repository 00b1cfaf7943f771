"""The paper's Atari environment (section 5.1) as a Gymnasium env over the native core."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from ale_py import ALEInterface, LoggerMode, roms
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from saac import _core, validation
from saac.envs import _checks
from saac.envs._checks import seed_split
from saac.envs.games import SCREEN_SHAPE, facts

OBS_DTYPES = ("float32", "uint8")
"""``float32``: the paper's channel-first normalised frames; ``uint8``: channel-last image frames
of the area-averaged pixels, the kind SB3's CNN policies and Atari wrappers take."""

_WRAPPER_SETTING = "a setting of SB3's AtariWrapper / gymnasium's AtariPreprocessing, not of the env: wrap the env in one (make_atari_env(..., wrapper_kwargs=...))"
KEYWORD_HINTS: dict[str, str] = {
    "frameskip": "ALE's name; saac's is frame_skip, an int or (low, high) with both ends inclusive: ALE's frameskip=(2, 5) is frame_skip=(2, 4)",
    "repeat_action_probability": "ALE's name; saac's is sticky_prob, a probability in [0, 1]: saac's default 0.0, ALE's v5 ids' 0.25",
    "action_repeat_probability": "AtariWrapper's name; saac's is sticky_prob, a probability in [0, 1]",
    "obs_type": "ALE's name; saac's is color, 'rgb' or 'gray' (ALE's 'grayscale'), and obs_dtype, 'float32' or 'uint8'; there are no RAM observations",
    "grayscale_obs": "AtariPreprocessing's name; saac's is color='gray' (or 'rgb')",
    "screen_size": "AtariWrapper's name; saac's is size, an int or (height, width)",
    "scale_obs": "AtariPreprocessing's name; saac's frames are scaled to [0, 1] then normalised (normalize='none' for x / 255 alone; obs_dtype='uint8' for unscaled pixels)",
    "mode": "not offered: saac's Atari envs play the ROM's default mode",
    "difficulty": "not offered: saac's Atari envs play the ROM's default difficulty",
    "continuous": "not offered: saac's Atari actions are discrete (full_action_space=True gives all 18)",
    "continuous_action_threshold": "not offered: saac's Atari actions are discrete",
    "sound_obs": "not offered: saac's observations are frames only",
    "noop_max": _WRAPPER_SETTING,
    "terminal_on_life_loss": _WRAPPER_SETTING,
    "clip_reward": _WRAPPER_SETTING,
}
"""Other libraries' keywords (ALE's ``AtariEnv``, SB3's ``AtariWrapper``, gymnasium's
``AtariPreprocessing``) and what saac's Atari envs take instead, for the error they raise."""


def rom_ids() -> list[str]:
    """Every ALE ROM id shipped with ale-py (``"seaquest"``, ``"ms_pacman"``, ...)."""
    return list(roms.get_all_rom_ids())


class SaacAtariEnv(gym.Env[np.ndarray, np.int64]):
    """Atari with the paper's input pipeline (section 5.1), one native call per step.

    Each step repeats the action for ``k ~ U{low..high}`` frames (the paper: 2..4, as Gym's v4
    ids), sums the rewards and stops early at game over; optionally max-pools the last two
    frames. The last frame is cropped to the play region (per-game rows), area-averaged to
    ``size``, scaled to [0, 1] and normalised: ``fixed`` per-channel ``(x - mean) / std`` with
    the paper code's statistics, ``running`` EMA statistics (alpha 0.9999, bias-corrected,
    ``(x - m) / (s + 1e-8)``), or ``none``. Observations are float32 channel-first; with
    ``obs_dtype="uint8"`` they are the resized pixels before scaling, channel-last uint8
    ``(h, w, C)`` images in [0, 255] (what SB3's ``CnnPolicy`` and ``make_atari_env`` take):
    each the crop's area average rounded to the nearest integer. Where the crop is a multiple of
    ``size`` (the 160-row crops at 80x80: 2x2 blocks, halves rounded up) that is exactly
    ``cv2.resize(crop, size, interpolation=cv2.INTER_AREA)`` on the uint8 screen, elsewhere within
    one level of it; ``frame / 255`` is the ``normalize="none"`` float frame to within 0.5/255.

    All randomness comes from ``reset(seed=...)``: one seed split gives the frame-skip RNG's
    seed and ALE's. A seeded reset also clears the running normaliser, so a seed reproduces
    the whole stream.

    :param game: ALE ROM id (``"seaquest"``) or name (``"Seaquest"``).
    :param frame_skip: ``(low, high)`` inclusive bounds, or an int for a fixed skip.
    :param max_pool: max-pool the last two emulated frames (off, as in the paper).
    :param sticky_prob: ALE's ``repeat_action_probability`` (0, as in the paper).
    :param crop: ``(top, bottom)`` rows (half-open) of the 210x160 screen, or
        ``(top, bottom, left, right)``; default the game's row of the crop table.
    :param size: output side (int) or ``(height, width)``; 80 as in the paper.
    :param color: ``"rgb"`` (the paper) or ``"gray"``.
    :param normalize: ``"fixed"`` (default where the game has statistics), ``"running"``
        (default elsewhere) or ``"none"``.
    :param full_action_space: use all 18 actions instead of the game's minimal set.
    :param max_num_frames_per_episode: ALE's truncation limit in frames.
    :param render_mode: ``"rgb_array"`` or None.
    :param obs_dtype: ``"float32"`` (the paper's frames) or ``"uint8"`` (image frames; ``normalize``
        must then be ``"none"`` or left out).

    Other libraries' keywords (ALE's ``frameskip``, ``repeat_action_probability``, ``obs_type``,
    ...) raise a ``TypeError`` that names saac's equivalent (``KEYWORD_HINTS``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 60}
    action_space: spaces.Discrete

    def __init__(
        self,
        game: str = "seaquest",
        frame_skip: int | tuple[int, int] = (2, 4),
        max_pool: bool = False,
        sticky_prob: float = 0.0,
        crop: tuple[int, ...] | None = None,
        size: int | tuple[int, int] = 80,
        color: str = "rgb",
        normalize: str | None = None,
        full_action_space: bool = False,
        max_num_frames_per_episode: int = 108_000,
        render_mode: str | None = None,
        obs_dtype: str = "float32",
        **unknown: Any,
    ) -> None:
        _checks.reject_keywords(type(self), unknown, KEYWORD_HINTS)
        self.game = self._rom_id(game)
        self.frame_skip = _checks.frame_skip_bounds(frame_skip)
        self.sticky_prob = validation.probability("sticky_prob", sticky_prob)
        self.max_pool = validation.boolean("max_pool", max_pool)
        full_action_space = validation.boolean("full_action_space", full_action_space)
        validation.integer("max_num_frames_per_episode", max_num_frames_per_episode, low=1)
        game_facts = facts(self.game)
        self.crop = _checks.crop_window(game_facts.rows if crop is None else crop, SCREEN_SHAPE)
        self.size = _checks.size_pair(size)
        _checks.check_size_fits(self.size, self.crop)
        self.color = _checks.color_mode(color)
        self.obs_dtype = validation.choice("obs_dtype", obs_dtype, OBS_DTYPES)
        has_stats = game_facts.mean is not None
        if self.obs_dtype == "uint8":
            if normalize not in (None, "none"):
                raise ValueError(
                    f"normalize must be 'none' or left out with obs_dtype='uint8' (uint8 frames are the pixels "
                    f"before scaling; SB3 scales images itself), got {normalize!r}"
                )
            normalize = "none"
        self.normalize = _checks.normalize_mode(normalize if normalize is not None else ("fixed" if has_stats else "running"))
        mean = std = None
        if self.normalize == "fixed":
            if not has_stats:
                raise ValueError(
                    f"normalize='fixed' needs per-game statistics, which {self.game!r} lacks; allowed for it: 'running' or 'none'"
                )
            mean, std = list(game_facts.mean), list(game_facts.std)  # type: ignore[arg-type]
            if self.color == "gray":
                mean, std = _checks.gray_stats(mean, std)
        validation.choice("render_mode", render_mode, (None, "rgb_array"))
        self.render_mode = render_mode

        self.ale = ALEInterface()
        self.ale.setLoggerMode(LoggerMode.Error)
        self.ale.setFloat("repeat_action_probability", self.sticky_prob)
        self.ale.setInt("max_num_frames_per_episode", max_num_frames_per_episode)
        skip_seed, ale_seed = seed_split(None)
        self._load(ale_seed)
        action_set = self.ale.getLegalActionSet() if full_action_space else self.ale.getMinimalActionSet()
        self._actions = list(action_set)
        self._meanings = [a.name for a in self._actions]
        channels = _checks.channels(self.color)
        frames = _core.FramePreprocessor(SCREEN_SHAPE, self.crop, self.size, self.color, self.normalize, mean, std)
        self._core = _core.AtariCore(self.ale, self._actions, self.frame_skip, self.max_pool, frames, seed=skip_seed)
        self.action_space = spaces.Discrete(len(self._actions))
        self._blocks = _block_area(self.crop, self.size)
        if self.obs_dtype == "uint8":
            self.observation_space = spaces.Box(0, 255, (*self.size, channels), dtype=np.uint8)
        else:
            low, high = _checks.unit_bounds(self.normalize, mean, std, channels, self.size)
            self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._needs_reset = True

    @staticmethod
    def _rom_id(game: str) -> str:
        ids = rom_ids()
        if isinstance(game, str):
            if game in ids:
                return game
            by_name = {_rom_name(r).lower(): r for r in ids}
            if game.lower() in by_name:
                return by_name[game.lower()]
        raise ValueError(f"game must be one of ale-py's ROMs ({', '.join(ids)}), got {game!r}")

    def _load(self, ale_seed: int) -> None:
        # ALE settings (seed, sticky actions) take effect at loadROM.
        self.ale.setInt("random_seed", np.int32(np.uint32(ale_seed).view(np.int32)).item())
        rom = roms.get_rom_path(self.game)
        assert rom is not None, f"ale-py lists {self.game!r} but has no ROM file for it"
        self.ale.loadROM(rom)

    @property
    def action_meanings(self) -> list[str]:
        """ALE's names of the actions, in the order of ``action_space`` (``["NOOP", "FIRE", ...]``)."""
        return list(self._meanings)

    def get_action_meanings(self) -> list[str]:
        """ALE's names of the actions, as ale-py's ``AtariEnv.get_action_meanings`` (SB3's Atari
        wrappers read it: ``NoopResetEnv``, ``FireResetEnv``)."""
        return list(self._meanings)

    def _frame(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_dtype == "float32":
            return obs
        return _to_uint8(obs, self._blocks)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed, options=options)
        if seed is not None:
            skip_seed, ale_seed = seed_split(seed)
            self._load(ale_seed)
            self._core.seed(skip_seed)
            self._core.reset_stats()
        self.ale.reset_game()
        obs = self._frame(self._core.observe())
        self._needs_reset = False
        return obs, self._info(0, 0)

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise ResetNeeded("step() called before reset() or after the episode ended; call reset() first")
        a = _checks.discrete_action(action, self.action_space, self._meanings)
        obs, reward, _, skip, frames = self._core.step(a)
        terminated = bool(self.ale.game_over(with_truncation=False))
        truncated = bool(self.ale.game_truncated()) and not terminated
        self._needs_reset = terminated or truncated
        return self._frame(obs), float(reward), terminated, truncated, self._info(skip, frames)

    def _info(self, skip: int, frames: int) -> dict[str, Any]:
        return {
            "lives": self.ale.lives(),
            "frame_number": self.ale.getFrameNumber(),
            "episode_frame_number": self.ale.getEpisodeFrameNumber(),
            "skip": frames,
            "skip_drawn": skip,
        }

    @property
    def running_stats(self) -> tuple[float, float, int] | None:
        """The running normaliser's (mean, std, count) before bias correction, or None."""
        return self._core.running_stats

    def render(self) -> np.ndarray | None:
        if self.render_mode == "rgb_array":
            return self.ale.getScreenRGB()
        return None


def _block_area(crop: tuple[int, int, int, int], size: tuple[int, int]) -> int | None:
    """Pixels per output pixel when the resize averages whole blocks (the paper's 160x160 -> 80x80:
    2x2 = 4), else None (fractional weights)."""
    top, bottom, left, right = crop
    (rows, r), (cols, c) = divmod(bottom - top, size[0]), divmod(right - left, size[1])
    return rows * cols if r == 0 and c == 0 else None


def _to_uint8(frame: np.ndarray, blocks: int | None) -> np.ndarray:
    """A ``normalize="none"`` float frame ``(C, h, w)`` in [0, 1] -> uint8 ``(h, w, C)`` pixels.
    Whole blocks: the block's integer sum (exact: float error is far below 1) rounded to its mean,
    halves up, as OpenCV's INTER_AREA on uint8; otherwise ``rint(255 x)``."""
    if blocks is None:
        pixels = np.rint(frame * 255.0)
    else:
        pixels = np.floor((np.rint(frame * (255.0 * blocks)) + blocks // 2) / blocks)
    return np.ascontiguousarray(np.clip(pixels, 0, 255).astype(np.uint8).transpose(1, 2, 0))


def _rom_name(rom_id: str) -> str:
    from ale_py.registration import rom_id_to_name

    return rom_id_to_name(rom_id)


PaperAtari = SaacAtariEnv
"""``SaacAtariEnv`` under the name that ``saac/<Game>-v0`` is registered with (``ENTRY_POINT``)."""

ENTRY_POINT = "saac.envs.atari:PaperAtari"
"""The entry point of ``saac/<Game>-v0``. It avoids the substring ``AtariEnv`` on purpose: rl-zoo3
takes any env whose entry point contains it for ALE's and applies its Atari block (AtariWrapper,
4-frame stacking) to it, which would turn saac's normalised 3x80x80 frames into stacked 84x84 grey ones."""
