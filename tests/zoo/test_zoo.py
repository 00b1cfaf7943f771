"""rl-zoo3 (2.9.2) as a user runs it: ``python -m saac.zoo train|enjoy|record_video`` with saac's
algorithms and shipped hyperparameters, and the plain ``rl_zoo3.train --gym-packages saac`` route.
rl-zoo3's scripts parse ``sys.argv`` and patch gymnasium, so each runs in its own process."""

from __future__ import annotations

import os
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
SAAC_ALGOS = {"saac_a2c": "A2C", "saac_ppo": "PPO", "recurrent_a2c": "RecurrentA2C", "saac_ddpg": "DDPG", "saac_td3": "TD3"}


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
    """An SA3C agent (RecurrentA2C) trained 2000 steps on saac/CueRecall-v0 with saac's file."""
    logs = tmp_path_factory.mktemp("zoo") / "logs"
    argv = ["-m", "saac.zoo", "train", "--algo", "recurrent_a2c", "--env", "saac/CueRecall-v0", "-n", "2000"]
    out = run(*argv, "-f", str(logs), "--eval-freq", "-1", "--seed", "0", cwd=logs.parent)
    assert "saac/hyperparams/recurrent_a2c.yml" in out.stdout  # found without -conf
    return logs


def test_zoo_names_saac_algorithms_and_acer_once_saac_has_it():
    algos = saac.zoo.zoo_algos()
    for name, cls in SAAC_ALGOS.items():
        assert algos[name] is getattr(saac, cls)
    assert ("saac_acer" in algos) == hasattr(saac, "ACER")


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
    algos = {a for a, _ in built}
    assert algos == {*SAAC_ALGOS, "a2c", *(["saac_acer"] if hasattr(saac, "ACER") else [])}
    vec_envs = {(a, e): v for a, e, v in (line.split()[1:] for line in out.stdout.splitlines() if line.startswith("env "))}
    for (algo, env_id), vec_env in vec_envs.items():  # the MinAtar ids train on the native vector, the others on DummyVecEnv
        assert vec_env == ("MinAtarVecEnv" if "MinAtar" in env_id else "DummyVecEnv"), (algo, env_id)
    assert sum("MinAtar" in e for _, e in vec_envs) == 4  # one shared entry in each of the four files that have them


def test_recurrent_a2c_trains_and_enjoy_plays_it_with_its_state(cue_logs):
    data = saved_model(cue_logs, "recurrent_a2c", "saac/CueRecall-v0")
    assert data["policy_class"] is saac.SA3CPolicy and data["num_timesteps"] >= 2000
    argv = ["-m", "saac.zoo", "enjoy", "--algo", "recurrent_a2c", "--env", "saac/CueRecall-v0", "--no-render", "-n", "200"]
    out = run(*argv, "-f", str(cue_logs), cwd=cue_logs.parent)
    assert "33 Episodes" in out.stdout  # 200 steps of 6-step episodes (cue, 4 blanks, query)
    assert "Mean episode length: 6.00" in out.stdout


def test_record_video_writes_an_mp4_of_the_sa3c_agent(cue_logs, tmp_path):
    argv = ["-m", "saac.zoo", "record_video", "--algo", "recurrent_a2c", "--env", "saac/CueRecall-v0", "-n", "60"]
    run(*argv, "-f", str(cue_logs), "-o", str(tmp_path), cwd=cue_logs.parent)
    (video,) = tmp_path.glob("*.mp4")
    frames = read_video(video)
    assert len(frames) >= 60 and frames[0].shape == (48, 96, 3)  # CueRecall's 3 x 6 grid of 16-pixel cells


def test_saac_a2c_trains_and_enjoys_on_cartpole(tmp_path):
    logs = tmp_path / "logs"
    run("-m", "saac.zoo", "train", "--algo", "saac_a2c", "--env", "CartPole-v1", "-n", "2000", "-f", str(logs),
        "--eval-freq", "-1", "--seed", "0", cwd=tmp_path)  # fmt: skip
    data = saved_model(logs, "saac_a2c", "CartPole-v1")
    assert data["policy_class"] is saac.StochasticActPolicy and data["policy_kwargs"]["stochastic"] == "half"
    out = run("-m", "saac.zoo", "enjoy", "--algo", "saac_a2c", "--env", "CartPole-v1", "-f", str(logs), "--no-render",
              "-n", "200", cwd=tmp_path)  # fmt: skip
    assert "Mean reward" in out.stdout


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
