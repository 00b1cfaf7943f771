"""Gymnasium environments of the paper (section 5.1) and their wrappers.

``import saac`` registers ``saac/<Game>-v0`` for every ALE game, ``saac/CarRacing-v0`` and
``saac/BipedalWalker-v0``, and ``saac/MinAtar-<Game>-v0`` for MinAtar's five games;
``gymnasium.make("saac:saac/Seaquest-v0")`` imports saac itself.
"""

from __future__ import annotations

import gymnasium as gym

from saac.envs.atari import ENTRY_POINT as ATARI_ENTRY_POINT
from saac.envs.atari import SaacAtariEnv, rom_ids, seed_split
from saac.envs.bipedal_walker import make_bipedal_walker
from saac.envs.car_racing import make_car_racing
from saac.envs.games import GAMES, PAPER_GAMES, GameFacts, facts
from saac.envs.memory import CueRecall
from saac.envs.minatar import MinAtarEnv
from saac.envs.minatar import env_ids as minatar_env_ids
from saac.envs.minatar_vec import MinAtarVecEnv
from saac.envs.vec import GroupedSubprocVecEnv, GroupSteppingVecEnv
from saac.envs.wrappers import CropResize, DiscretizeActions, ObservationNormalizer, StochasticFrameSkip

__all__ = [
    "GAMES",
    "PAPER_GAMES",
    "CropResize",
    "CueRecall",
    "DiscretizeActions",
    "GameFacts",
    "GroupedSubprocVecEnv",
    "GroupSteppingVecEnv",
    "MinAtarEnv",
    "MinAtarVecEnv",
    "ObservationNormalizer",
    "SaacAtariEnv",
    "StochasticFrameSkip",
    "atari_env_ids",
    "facts",
    "make_bipedal_walker",
    "make_car_racing",
    "minatar_env_ids",
    "register_envs",
    "rom_ids",
    "seed_split",
]


def atari_env_ids() -> list[str]:
    """``saac/<Game>-v0`` for every ALE ROM."""
    from ale_py.registration import rom_id_to_name

    return [f"saac/{rom_id_to_name(r)}-v0" for r in rom_ids()]


def register_envs() -> None:
    """Register saac's environments with Gymnasium (idempotent)."""
    from ale_py.registration import rom_id_to_name

    for rom in rom_ids():
        env_id = f"saac/{rom_id_to_name(rom)}-v0"
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=ATARI_ENTRY_POINT, kwargs={"game": rom})
    if "saac/CarRacing-v0" not in gym.registry:
        gym.register("saac/CarRacing-v0", entry_point="saac.envs.car_racing:make_car_racing", max_episode_steps=1000)
    if "saac/CueRecall-v0" not in gym.registry:
        gym.register("saac/CueRecall-v0", entry_point="saac.envs.memory:CueRecall")
    from saac.envs.minatar import GAMES as MINATAR_GAMES
    from saac.envs.minatar import MAX_EPISODE_STEPS as MINATAR_MAX_EPISODE_STEPS

    for game in MINATAR_GAMES:
        if f"saac/MinAtar-{game}-v0" not in gym.registry:
            gym.register(
                f"saac/MinAtar-{game}-v0",
                entry_point="saac.envs.minatar:MinAtarEnv",
                kwargs={"game": game},
                max_episode_steps=MINATAR_MAX_EPISODE_STEPS,
            )
    if "saac/BipedalWalker-v0" not in gym.registry:
        gym.register(
            "saac/BipedalWalker-v0",
            entry_point="saac.envs.bipedal_walker:make_bipedal_walker",
            max_episode_steps=1600,
            reward_threshold=300,
        )
