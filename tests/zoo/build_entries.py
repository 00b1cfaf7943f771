"""Builds the model of every distinct entry of saac's hyperparameter files the way rl-zoo3's
``train`` does (``ExperimentManager.setup_experiment``: its hyperparameter preprocessing, env
wrappers, policy import), with one env each, and prints ``built algo env_id model policy trunk obs_shape``
per entry. Run in its own process (``python -m tests.zoo.build_entries <log folder>``): it imports
rl_zoo3, which patches gymnasium."""

from __future__ import annotations

import argparse
import json
import sys

from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

import saac.zoo


def main(log_folder: str) -> None:
    algos = saac.zoo.register_algos()
    from rl_zoo3.exp_manager import ExperimentManager

    seen: set[tuple[str, str]] = set()
    for algo in [*saac.zoo.ZOO_NAMES, "a2c"]:
        path = saac.zoo.hyperparams_file(algo)
        if algo not in algos or path is None:
            continue
        for env_id, settings in saac.zoo.hyperparams(algo).items():
            key = (algo, json.dumps(settings, sort_keys=True))
            if key in seen:  # ids that share an anchor share their settings
                continue
            seen.add(key)
            exp = ExperimentManager(
                argparse.Namespace(), algo, env_id, log_folder, n_timesteps=1, eval_freq=-1,
                hyperparams={"n_envs": 1}, config=str(path), seed=0, verbose=0,
            )  # fmt: skip
            out = exp.setup_experiment()
            assert out is not None
            model = out[0]
            trunk = next(m for m in model.policy.modules() if isinstance(m, BaseFeaturesExtractor))  # the actor's for TD3Policy
            shape = ",".join(map(str, model.observation_space.shape))
            print(
                "built", algo, env_id, type(model).__name__, type(model.policy).__name__, type(trunk).__name__, shape, flush=True
            )
            assert model.env is not None
            print("env", algo, env_id, type(model.env.unwrapped).__name__, flush=True)
            model.env.close()


if __name__ == "__main__":
    main(sys.argv[1])
