"""``python -m saac.bench`` as a user meets it: a preset's env settings stay with the preset's
envs (an env named on the command line trains on its own defaults; a mix is refused naming
where each setting came from), and ``presets`` lists one line per preset."""

from __future__ import annotations

import pytest

from saac.bench import PRESETS, ProtocolConfig, from_preset
from saac.bench.__main__ import main
from saac.bench.config import PRESET_FAMILIES, PRESET_REGISTRY
from saac.bench.runner import read_json, run_dir

SHORT_KWARGS = ProtocolConfig().env_kwargs  # the short preset's (ProtocolConfig's default): saac/CueRecall-v0's
TINY_RUN = ["--runs", "1", "--n-envs", "2", "--updates", "2", "--val-every", "1", "--val-episodes", "1", "--test-seeds", "1",
            "--test-episodes", "1", "--variance-checkpoints", "0", "--vote-states", "0", "--max-eval-steps", "20",
            "--schemes", "map", "--table-scheme", "map", "--executor", "inline", "--no-progress"]  # fmt: skip


@pytest.mark.parametrize(
    "argv, model",
    [
        (["--env", "CartPole-v1", "--models", "SA-A2C"], "SA-A2C"),  # the short preset's n_cues, delay stay behind
        (["--preset", "acer", "--envs", "CartPole-v1", "--models", "ACER", "--learning-starts", "20", "--buffer-size", "100"],
         "ACER"),  # the acer preset's cut_bar stays behind
    ],
)  # fmt: skip
def test_an_env_named_on_the_command_line_trains_without_the_presets_env_kwargs(tmp_path, capsys, one_torch_thread, argv, model):
    assert main(["run", *argv, *TINY_RUN, "--results", str(tmp_path)]) == 0, capsys.readouterr().err
    assert read_json(run_dir(tmp_path, "CartPole-v1", model, 0) / "state.json")["status"] == "done"
    assert read_json(tmp_path / "config.json")["identity"]["env_kwargs"] == {}


def test_a_presets_env_kwargs_stay_with_its_own_envs():
    assert from_preset("short").env_kwargs == SHORT_KWARGS == {"n_cues": 6, "delay": 3}
    assert from_preset("short", envs=["saac/CueRecall-v0"]).env_kwargs == SHORT_KWARGS  # its own env: kept
    assert from_preset("short", envs=["CartPole-v1"]).env_kwargs == {}
    assert from_preset("acer", envs=["saac/CarRacing-v0"]).env_kwargs == {"cut_bar": False}
    assert from_preset("acer", envs=["CartPole-v1"]).env_kwargs == {}
    given = from_preset("short", envs=["saac/CueRecall-v0", "CartPole-v1"], env_kwargs={"render_mode": None})
    assert given.env_kwargs == {"render_mode": None}  # given explicitly: used as given


def test_a_mix_of_the_presets_envs_and_others_is_refused_naming_where_each_setting_came_from(tmp_path, capsys):
    with pytest.raises(ValueError) as e:
        from_preset("short", envs=["saac/CueRecall-v0", "CartPole-v1"])
    message = str(e.value)
    assert message.startswith("env_kwargs {'n_cues': 6, 'delay': 3} come from preset 'short', for its envs ['saac/CueRecall-v0']")
    assert "the envs ['CartPole-v1'] were given (envs, --envs)" in message and "--env-kwargs" in message
    assert main(["run", "--envs", "saac/CueRecall-v0,CartPole-v1", "--results", str(tmp_path / "r")]) == 2
    assert capsys.readouterr().err.strip() == f"error: {message}"
    assert not (tmp_path / "r").exists()  # refused before anything was written


def test_presets_lists_one_line_per_preset_and_a_named_preset_keeps_its_full_table(capsys):
    assert main(["presets"]) == 0
    lines = capsys.readouterr().out.splitlines()
    listed = [line for line in lines if line.split(" ", 1)[0] in PRESETS]
    assert len(listed) == len(PRESETS) and len(lines) <= len(PRESETS) + 2  # one line each and a hint
    for line, (name, preset) in zip(listed, PRESET_REGISTRY.items()):
        assert line.split()[:2] == [name, PRESET_FAMILIES[name]] and preset.summary and preset.summary in line
        assert line.endswith("envs: " + ", ".join(from_preset(name).envs))
    assert set(PRESET_FAMILIES.values()) == {"A3C", "DDPG", "ACER", "DQN"}
    assert main(["presets", "acer"]) == 0
    table = capsys.readouterr().out.splitlines()
    shown = {t.split()[0] for t in table if t.startswith("  ")}
    own = set(ProtocolConfig().identity(["acer"])) | {"models", "envs", "runs"}  # the protocol's and ACER's settings
    assert table[0] == "preset 'acer'" and shown >= own
    assert "dqn_defaults" not in shown and "tau" not in shown  # another family's, which the preset does not name
    assert any(t.split()[:2] == ["env_kwargs", '{"cut_bar":'] for t in table)
