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
    ``(x - m) / (s + 1e-8)``), or ``none``. Observations are float32 channel-first.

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
    ) -> None:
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
        has_stats = game_facts.mean is not None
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

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed, options=options)
        if seed is not None:
            skip_seed, ale_seed = seed_split(seed)
            self._load(ale_seed)
            self._core.seed(skip_seed)
            self._core.reset_stats()
        self.ale.reset_game()
        obs = self._core.observe()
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
        return obs, float(reward), terminated, truncated, self._info(skip, frames)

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


def _rom_name(rom_id: str) -> str:
    from ale_py.registration import rom_id_to_name

    return rom_id_to_name(rom_id)


PaperAtari = SaacAtariEnv
"""``SaacAtariEnv`` under the name that ``saac/<Game>-v0`` is registered with (``ENTRY_POINT``)."""

ENTRY_POINT = "saac.envs.atari:PaperAtari"
"""The entry point of ``saac/<Game>-v0``. It avoids the substring ``AtariEnv`` on purpose: rl-zoo3
takes any env whose entry point contains it for ALE's and applies its Atari block (AtariWrapper,
4-frame stacking) to it, which would turn saac's normalised 3x80x80 frames into stacked 84x84 grey ones."""
