"""rl-zoo3 (2.9.2) as a user runs it: ``python -m saac.zoo train|enjoy|record_video`` with saac's
algorithms and shipped hyperparameters, and the plain ``rl_zoo3.train --gym-packages saac`` route.
rl-zoo3's scripts parse ``sys.argv`` and patch gymnasium, so each runs in its own process."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import yaml
from stable_baselines3.common.save_util import load_from_zip_file

import saac
import saac.zoo
from saac.zoo.__main__ import with_default_config
from tests.envs.test_render import read_video

ROOT = Path(__file__).resolve().parents[2]
SAAC_ALGOS = {"saac_a2c": "A2C", "saac_ppo": "PPO", "recurrent_a2c": "RecurrentA2C", "saac_ddpg": "DDPG", "saac_td3": "TD3",
              "saac_acer": "ACER", "saac_dqn": "DQN", "saac_qrdqn": "QRDQN"}  # fmt: skip
CUE = ["--env", "saac/CueRecall-v0", "--env-kwargs", "delay:2"]  # a 2-step delay: learnt within 20k steps


def run(*argv: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``python <argv>`` in ``cwd`` on one thread; fails the test with the end of stderr if it fails."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, *argv], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    return out


def saved_model(logs: Path, algo: str, env_id: str) -> dict:
    """The data of the model rl-zoo3 saved (without unpickling its schedules, which may be rl_zoo3's)."""
    name = env_id.replace("/", "-")
    data, _, _ = load_from_zip_file(
        logs / algo / f"{name}_1" / f"{name}.zip", custom_objects={"lr_schedule": None, "learning_rate": 0.0}
    )
    return data


@pytest.fixture(scope="module")
def cue_logs(tmp_path_factory) -> Path:
    """An SA3C agent (RecurrentA2C) trained 20k steps on saac/CueRecall-v0 (delay 2) with saac's
    file (rollouts of 8 steps): it has learnt to remember the cue."""
    logs = tmp_path_factory.mktemp("zoo") / "logs"
    argv = ["-m", "saac.zoo", "train", "--algo", "recurrent_a2c", *CUE, "-n", "20000", "-params", "n_steps:8"]
    out = run(*argv, "-f", str(logs), "--eval-freq", "-1", "--seed", "0", cwd=logs.parent)
    assert "saac/hyperparams/recurrent_a2c.yml" in out.stdout  # found without -conf
    return logs


def test_zoo_names_every_saac_algorithm():
    algos = saac.zoo.zoo_algos()
    for name, cls in SAAC_ALGOS.items():
        assert algos[name] is getattr(saac, cls)


def test_train_adds_saac_config_only_where_saac_has_one():
    def conf(argv: list[str]) -> str | None:
        out = with_default_config(argv)
        return Path(out[out.index("-conf") + 1]).name if "-conf" in out else None

    assert conf(["--algo", "saac_a2c", "--env", "CartPole-v1"]) == "saac_a2c.yml"
    assert conf(["--env=saac/CueRecall-v0", "--algo=recurrent_a2c", "-n", "10"]) == "recurrent_a2c.yml"
    assert conf(["--algo", "a2c", "--env", "saac/Seaquest-v0"]) == "a2c.yml"  # saac's entry for SB3's A2C
    assert conf(["--algo", "a2c", "--env", "CartPole-v1"]) is None  # rl-zoo3's own tuned file
    assert conf(["--algo", "ppo"]) is None
    mine = ["--algo", "saac_a2c", "-conf", "mine.yml"]
    assert with_default_config(mine) == mine


def test_hyperparams_ship_in_the_package_and_name_registered_envs():
    folder = saac.zoo.hyperparams_dir()
    assert folder == Path(saac.__file__).parent / "hyperparams"  # inside the package: the wheel carries it
    for algo in [*saac.zoo.ZOO_NAMES, "a2c"]:
        entries = saac.zoo.hyperparams(algo)
        assert entries, f"no {algo}.yml"
        assert "atari" not in entries and "default" not in entries
        for env_id, settings in entries.items():
            assert env_id in gym.registry, env_id
            assert {"n_timesteps", "policy"} <= set(settings), env_id
            assert "frame_stack" not in settings, env_id
    atari = {f"saac/{g}-v0" for g in ("Pong", "Seaquest", "Breakout", "BeamRider", "Qbert", "MsPacman", "Boxing", "Freeway")}
    for algo in ("saac_a2c", "saac_ppo", "recurrent_a2c", "saac_acer", "a2c"):
        assert atari <= set(saac.zoo.hyperparams(algo)), algo
    for algo in ("saac_ddpg", "saac_td3"):
        assert {"Pendulum-v1", "saac/BipedalWalker-v0"} <= set(saac.zoo.hyperparams(algo))
    assert "saac/CueRecall-v0" in saac.zoo.hyperparams("recurrent_a2c")
    for algo in ("saac_dqn", "saac_qrdqn"):
        entries = saac.zoo.hyperparams(algo)
        assert {"CartPole-v1", *saac.envs.minatar_env_ids()} <= set(entries), algo
        assert not any(k.startswith("exploration") for e in entries.values() for k in e)  # the noise variants explore alone
    assert set(saac.envs.minatar_env_ids()) <= set(saac.zoo.hyperparams("recurrent_a2c"))


def test_saac_atari_ids_are_not_ale_to_rl_zoo3():
    # rl-zoo3 calls an env Atari when its entry point contains "AtariEnv" and then wraps it for ALE
    spec = gym.spec("saac/Pong-v0")
    assert "AtariEnv" not in str(spec.entry_point)
    assert type(gym.make("saac/Pong-v0").unwrapped) is saac.SaacAtariEnv


def test_every_shipped_entry_builds_its_model_through_rl_zoo3(tmp_path):
    out = run("-m", "tests.zoo.build_entries", str(tmp_path), cwd=ROOT)
    rows = [line.split()[1:] for line in out.stdout.splitlines() if line.startswith("built ")]
    built = {(algo, env_id): rest for algo, env_id, *rest in rows}
    assert built[("saac_a2c", "saac/Pong-v0")] == ["A2C", "StochasticActPolicy", "PaperConvTrunk", "3,80,80"]
    assert built[("recurrent_a2c", "saac/Seaquest-v0")] == ["RecurrentA2C", "SA3CPolicy", "PaperConvTrunk", "3,80,80"]
    assert built[("recurrent_a2c", "saac/MinAtar-Breakout-v0")] == ["RecurrentA2C", "SA3CPolicy", "MinAtarTrunk", "4,10,10"]
    assert built[("saac_ddpg", "saac/BipedalWalker-v0")][:2] == ["DDPG", "StochasticActorPolicy"]
    assert built[("a2c", "saac/Pong-v0")] == ["A2C", "StochasticActPolicy", "PaperConvTrunk", "3,80,80"]
    assert built[("saac_dqn", "saac/MinAtar-Breakout-v0")] == ["DQN", "StochasticQPolicy", "MinAtarConvTrunk", "4,10,10"]
    assert built[("saac_qrdqn", "CartPole-v1")] == ["QRDQN", "StochasticQuantilePolicy", "FlattenExtractor", "4"]
    algos = {a for a, _ in built}
    assert algos == {*SAAC_ALGOS, "a2c"}
    vec_envs = {(a, e): v for a, e, v in (line.split()[1:] for line in out.stdout.splitlines() if line.startswith("env "))}
    for (algo, env_id), vec_env in vec_envs.items():  # the MinAtar ids train on the native vector, the others on DummyVecEnv
        assert vec_env == ("MinAtarVecEnv" if "MinAtar" in env_id else "DummyVecEnv"), (algo, env_id)
    assert sum("MinAtar" in e for _, e in vec_envs) == 6  # one shared entry in each of the six files that have them


def test_recurrent_a2c_trains_and_enjoy_plays_it_with_its_state(cue_logs):
    data = saved_model(cue_logs, "recurrent_a2c", "saac/CueRecall-v0")
    assert data["policy_class"] is saac.SA3CPolicy and data["num_timesteps"] >= 20000
    argv = ["-m", "saac.zoo", "enjoy", "--algo", "recurrent_a2c", *CUE, "--no-render", "-n", "200"]
    out = run(*argv, "-f", str(cue_logs), cwd=cue_logs.parent)
    assert "50 Episodes" in out.stdout and "Mean episode length: 4.00" in out.stdout  # cue, 2 blanks, query
    # the query looks the same whatever the cue: played without the LSTM state, the answer is a coin flip
    # (mean reward about 0); played with it, the trained agent answers every cue
    assert re.search(r"Mean reward: 1\.00 \+/- 0\.00", out.stdout), out.stdout[-500:]


def test_record_video_writes_an_mp4_of_the_sa3c_agent(cue_logs, tmp_path):
    argv = ["-m", "saac.zoo", "record_video", "--algo", "recurrent_a2c", *CUE, "-n", "60"]
    run(*argv, "-f", str(cue_logs), "-o", str(tmp_path), cwd=cue_logs.parent)
    (video,) = tmp_path.glob("*.mp4")
    frames = read_video(video)
    assert len(frames) >= 60 and frames[0].shape == (48, 64, 3)  # CueRecall's 3 x 4 grid of 16-pixel cells (delay 2)


def test_saac_a2c_trains_and_enjoys_on_cartpole(tmp_path):
    logs = tmp_path / "logs"
    run("-m", "saac.zoo", "train", "--algo", "saac_a2c", "--env", "CartPole-v1", "-n", "2000", "-f", str(logs),
        "--eval-freq", "-1", "--seed", "0", cwd=tmp_path)  # fmt: skip
    data = saved_model(logs, "saac_a2c", "CartPole-v1")
    assert data["policy_class"] is saac.StochasticActPolicy and data["policy_kwargs"]["stochastic"] == "half"
    out = run("-m", "saac.zoo", "enjoy", "--algo", "saac_a2c", "--env", "CartPole-v1", "-f", str(logs), "--no-render",
              "-n", "200", cwd=tmp_path)  # fmt: skip
    assert "Mean reward" in out.stdout


def test_saac_acer_trains_and_enjoys_on_cartpole(tmp_path):
    logs = tmp_path / "logs"
    run("-m", "saac.zoo", "train", "--algo", "saac_acer", "--env", "CartPole-v1", "-n", "2000", "-params", "replay_start:320",
        "-f", str(logs), "--eval-freq", "-1", "--seed", "0", cwd=tmp_path)  # fmt: skip
    data = saved_model(logs, "saac_acer", "CartPole-v1")
    assert data["policy_class"] is saac.SACERPolicy and data["replay_start"] == 320
    # 2000 steps of 8 envs x 20: 12 iterations, each an on-policy update and Poisson(4) replays once 320 are stored
    assert data["num_timesteps"] == 13 * 160 and data["_n_updates"] > 13
    out = run("-m", "saac.zoo", "enjoy", "--algo", "saac_acer", "--env", "CartPole-v1", "-f", str(logs), "--no-render",
              "-n", "1000", cwd=tmp_path)  # fmt: skip
    episodes = re.search(r"(\d+) Episodes\nMean reward: ([\d.]+)", out.stdout)
    assert episodes is not None and int(episodes.group(1)) >= 2 and float(episodes.group(2)) > 0


def test_saac_ddpg_trains_and_enjoys_on_pendulum(tmp_path):
    logs = tmp_path / "logs"
    run("-m", "saac.zoo", "train", "--algo", "saac_ddpg", "--env", "Pendulum-v1", "-n", "600", "-params", "learning_starts:300",
        "-f", str(logs), "--eval-freq", "-1", "--seed", "0", cwd=tmp_path)  # fmt: skip
    data = saved_model(logs, "saac_ddpg", "Pendulum-v1")
    assert data["policy_class"] is saac.StochasticActorPolicy  # SDDPG's (the file's policy)
    assert data["num_timesteps"] == 600 and data["_n_updates"] == 300  # one gradient step per step after 300
    out = run("-m", "saac.zoo", "enjoy", "--algo", "saac_ddpg", "--env", "Pendulum-v1", "-f", str(logs), "--no-render",
              "-n", "400", cwd=tmp_path)  # fmt: skip
    episodes = re.search(r"(\d+) Episodes\nMean reward: (-?[\d.]+)", out.stdout)  # Pendulum's episodes: 200 steps
    assert episodes is not None and int(episodes.group(1)) == 2 and -2000 < float(episodes.group(2)) < 0


QUANTILE_SA = saac.policies.StochasticQuantilePolicy


@pytest.mark.parametrize("algo,policy", [("saac_dqn", saac.StochasticQPolicy), ("saac_qrdqn", QUANTILE_SA)])
def test_saac_dqn_family_trains_and_enjoys_on_cartpole(algo, policy, tmp_path):
    logs = tmp_path / "logs"
    run("-m", "saac.zoo", "train", "--algo", algo, "--env", "CartPole-v1", "-n", "1500", "-params", "learning_starts:500",
        "-f", str(logs), "--eval-freq", "-1", "--seed", "0", cwd=tmp_path)  # fmt: skip
    data = saved_model(logs, algo, "CartPole-v1")
    assert data["policy_class"] is policy and data["policy_kwargs"]["neg_log_var"] == 6
    assert data["exploration_rate"] == 0.0 and data["_n_updates"] > 0  # SA: no epsilon-greedy; it trained
    out = run("-m", "saac.zoo", "enjoy", "--algo", algo, "--env", "CartPole-v1", "-f", str(logs), "--no-render",
              "-n", "1000", cwd=tmp_path)  # fmt: skip
    episodes = re.search(r"(\d+) Episodes\nMean reward: ([\d.]+)", out.stdout)  # CartPole ends within 500 steps
    assert episodes is not None and int(episodes.group(1)) >= 2 and float(episodes.group(2)) > 0


def test_plain_rl_zoo3_trains_sb3_a2c_with_saac_policy_on_saac_frames(tmp_path):
    logs = tmp_path / "logs"
    conf = saac.zoo.hyperparams_file("a2c")
    assert conf is not None
    run("-m", "rl_zoo3.train", "--algo", "a2c", "--env", "saac/Pong-v0", "--gym-packages", "saac", "-conf", str(conf),
        "-n", "200", "-params", "n_envs:2", "-f", str(logs), "--eval-freq", "-1", "--seed", "0", cwd=tmp_path)  # fmt: skip
    data = saved_model(logs, "a2c", "saac/Pong-v0")
    # saac's single normalised RGB frame, not the zoo's Atari block (grey 84x84, 4 frames stacked)
    assert data["observation_space"] == saac.SaacAtariEnv("pong").observation_space
    assert data["observation_space"].shape == (3, 80, 80) and data["observation_space"].dtype.name == "float32"
    assert data["policy_class"] is saac.StochasticActPolicy and data["n_envs"] == 2
    config = (logs / "a2c" / "saac-Pong-v0_1" / "saac-Pong-v0" / "config.yml").read_text()
    config = dict(yaml.load(config, Loader=yaml.UnsafeLoader))  # rl-zoo3 writes an OrderedDict and reads it so
    assert "frame_stack" not in config and config["policy"] == "saac.StochasticActPolicy"


def test_plain_rl_zoo3_with_its_own_file_does_not_take_saac_ids_for_ale(tmp_path):
    # rl-zoo3's a2c.yml has no saac/ entry: it falls back to its `default` block, not its `atari` one
    logs = tmp_path / "logs"
    out = run("-m", "rl_zoo3.train", "--algo", "a2c", "--env", "saac/Pong-v0", "--gym-packages", "saac", "-n", "20",
              "-f", str(logs), "--eval-freq", "-1", "--seed", "0", cwd=tmp_path)  # fmt: skip
    assert "Using 'default' hyperparameters" in out.stdout and "Stacking" not in out.stdout
    assert saved_model(logs, "a2c", "saac/Pong-v0")["observation_space"].shape == (3, 80, 80)


def test_rl_zoo3_stays_out_of_the_test_process():
    # importing rl_zoo3 patches gymnasium's TimeLimit; saac.zoo imports it only when it runs
    assert "rl_zoo3" not in sys.modules
    assert gym.wrappers.TimeLimit.__module__.startswith("gymnasium")
