"""saac's algorithms in rl-zoo3 (2.9.2): ``python -m saac.zoo train|enjoy|record_video ...``.

rl-zoo3 reads its ``--algo`` choices from ``rl_zoo3.ALGOS`` before it imports ``--gym-packages``,
so a package cannot add algorithms from there. ``saac.zoo`` adds saac's to that dict, then runs
rl-zoo3's own entry points unchanged; ``train`` without ``-conf`` reads saac's shipped file
``saac/hyperparams/<algo>.yml``. rl-zoo3 is the optional extra ``saac[zoo]``: importing this
module does not import it (importing rl_zoo3 patches gymnasium's ``TimeLimit``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

ZOO_NAMES: dict[str, str] = {
    "saac_a2c": "A2C",
    "saac_ppo": "PPO",
    "recurrent_a2c": "RecurrentA2C",
    "saac_ddpg": "DDPG",
    "saac_td3": "TD3",
    "saac_acer": "ACER",
    "saac_dqn": "DQN",
    "saac_qrdqn": "QRDQN",
}
"""rl-zoo3's ``--algo`` name -> the ``saac`` class it runs."""

COMMANDS = ("train", "enjoy", "record_video")
"""The rl-zoo3 entry points ``python -m saac.zoo`` runs."""


def zoo_algos() -> dict[str, type]:
    """saac's algorithms under their rl-zoo3 names; ``saac_acer`` only where ``saac`` has ``ACER``."""
    from saac import algos

    return {name: getattr(algos, cls) for name, cls in ZOO_NAMES.items() if hasattr(algos, cls)}


def register_algos() -> dict[str, Any]:
    """Adds :func:`zoo_algos` to ``rl_zoo3.ALGOS`` and returns that dict. Imports rl_zoo3,
    which patches gymnasium's ``TimeLimit`` for the rest of the process."""
    try:
        import rl_zoo3
    except ImportError as e:  # the extra is optional
        raise ImportError("saac.zoo needs rl-zoo3: pip install 'saac[zoo]' (rl_zoo3==2.9.2)") from e
    rl_zoo3.ALGOS.update(zoo_algos())
    return rl_zoo3.ALGOS


def hyperparams_dir() -> Path:
    """The folder of saac's shipped hyperparameter files (``<algo>.yml``, rl-zoo3's format)."""
    return Path(str(resources.files("saac") / "hyperparams"))


def hyperparams_file(algo: str) -> Path | None:
    """saac's hyperparameter file for rl-zoo3's ``algo`` (``saac_a2c``, ``recurrent_a2c``, ``a2c``, ...), or None."""
    path = hyperparams_dir() / f"{algo}.yml"
    return path if path.is_file() else None


def hyperparams(algo: str) -> dict[str, dict[str, Any]]:
    """The entries of saac's file for ``algo`` (env id -> settings), empty where saac ships none."""
    import yaml  # rl-zoo3's dependency, as the files are rl-zoo3's format

    path = hyperparams_file(algo)
    if path is None:
        return {}
    with path.open() as f:
        return dict(yaml.safe_load(f))


def default_config(algo: str, env_id: str) -> Path | None:
    """The ``-conf`` that ``saac.zoo train`` adds when none is given: saac's file for saac's own
    algorithms, and for rl-zoo3's (``a2c``, ``ppo``, ...) where saac's file has ``env_id``;
    otherwise None (rl-zoo3's own file)."""
    path = hyperparams_file(algo)
    if path is None or (algo not in ZOO_NAMES and env_id not in hyperparams(algo)):
        return None
    return path


__all__ = [
    "COMMANDS",
    "ZOO_NAMES",
    "default_config",
    "hyperparams",
    "hyperparams_dir",
    "hyperparams_file",
    "register_algos",
    "zoo_algos",
]
