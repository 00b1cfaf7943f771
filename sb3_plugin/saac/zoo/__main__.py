"""``python -m saac.zoo {train,enjoy,record_video} [rl-zoo3 arguments]``: rl-zoo3's scripts with
saac's algorithms in ``--algo`` (``saac_a2c``, ``saac_ppo``, ``recurrent_a2c``, ``saac_ddpg``,
``saac_td3``, ``saac_acer``, ``saac_dqn``, ``saac_qrdqn``) and saac's environments registered (no
``--gym-packages`` needed)."""

from __future__ import annotations

import argparse
import runpy
import sys
from collections.abc import Sequence

from saac.zoo import COMMANDS, default_config, register_algos

USAGE = f"usage: python -m saac.zoo {{{','.join(COMMANDS)}}} [rl-zoo3 arguments, see python -m saac.zoo train -h]"


def with_default_config(argv: Sequence[str]) -> list[str]:
    """``train``'s arguments with ``-conf`` set to saac's file (:func:`saac.zoo.default_config`)
    where the user gave none and saac has one; the defaults are rl-zoo3's (``--algo ppo``,
    ``--env CartPole-v1``)."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--algo", default="ppo")
    p.add_argument("--env", default="CartPole-v1")
    p.add_argument("-conf", "--conf-file", default=None)
    known, _ = p.parse_known_args(list(argv))
    config = None if known.conf_file is not None else default_config(known.algo, known.env)
    return [*argv, "-conf", str(config)] if config is not None else list(argv)


def main(argv: Sequence[str] | None = None) -> None:
    """Runs one of rl-zoo3's entry points on ``argv`` (default ``sys.argv[1:]``), whose first item
    names it, after adding saac's algorithms to ``rl_zoo3.ALGOS``."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(USAGE)
        raise SystemExit(0 if args else 2)
    command, rest = args[0], args[1:]
    if command not in COMMANDS:
        raise SystemExit(f"{USAGE}\nunknown command {command!r}")
    import saac  # noqa: F401  (registers saac's environments, as --gym-packages saac would)

    register_algos()
    if command == "train":
        rest = with_default_config(rest)
    sys.argv = [f"python -m saac.zoo {command}", *rest]  # rl-zoo3's scripts parse sys.argv
    if command == "train":
        from rl_zoo3.train import train

        train()
    elif command == "enjoy":
        from rl_zoo3.enjoy import enjoy

        enjoy()
    else:  # record_video is a script body, not a function
        runpy.run_module("rl_zoo3.record_video", run_name="__main__")


if __name__ == "__main__":
    main()
