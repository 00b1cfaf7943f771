"""The protocol's own settings and each family's algorithm settings: a results folder's identity
holds the protocol's settings and only its models' families' (an A3C folder carries no DQN
fields), folders written when every family's settings were stored still resume, and a family's
run is the same whatever the settings of the other families (so leaving them out of its
identity is safe: each is read by the families its metadata names, and no other)."""

from __future__ import annotations

import json

import pytest

from saac.bench import RunOptions, from_preset, run
from saac.bench.config.schema import FAMILY_SETTINGS, SETTINGS_FAMILIES, ProtocolConfig
from saac.bench.models import MODELS, settings_families
from saac.bench.protocol import ConfigMismatch, claim_results
from saac.bench.runner import run_dir
from tests.fingerprints.fingerprint import ENV, FAMILIES, run_fingerprint

OTHER_VALUES = {
    "gae_lambda": 0.9, "ent_coef": 0.05, "vf_coef": 1.0, "max_grad_norm": 7.0, "clip_reward": 3.0, "lstm_hidden_size": 24,
    "head_dim": 24, "lstm_init": "torch", "prob_clamp": 1e-6, "loss_norm": "episode", "buffer_size": 777, "batch_size": 12,
    "learning_starts": 33, "tau": 0.01, "critic_learning_rate": 3e-4, "ddpg_defaults": "lillicrap", "gradient_steps": 2,
    "replay_ratio": 1.0, "replay_noise": "fresh", "lr_schedule": "linear",
}  # fmt: skip
"""A valid value other than every preset's for each family-specific setting (dqn_defaults: the other of the two sets)."""
MODEL = {"a3c": "SA3C", "a2c": "SA-A2C", "ddpg": "SDDPG", "acer": "SACER", "dqn": "SA-DQN"}


def test_every_family_setting_names_known_families_and_every_model_has_a_family():
    assert set(OTHER_VALUES) | {"dqn_defaults"} == set(FAMILY_SETTINGS)
    assert all(set(f) <= set(SETTINGS_FAMILIES) and f for f in FAMILY_SETTINGS.values())
    assert set(settings_families(MODELS)) == set(SETTINGS_FAMILIES)
    assert [settings_families([MODEL[f]]) for f in SETTINGS_FAMILIES] == [[f] for f in SETTINGS_FAMILIES]


@pytest.mark.parametrize("family", SETTINGS_FAMILIES)
def test_a_familys_run_is_the_same_whatever_the_other_families_settings(tmp_path, family):
    spec = FAMILIES[family]
    cfg = from_preset(spec["preset"], runs=1, models=[MODEL[family]], **{"envs": [ENV[family]], **spec["overrides"]})
    foreign = {k: v for k, v in OTHER_VALUES.items() if family not in FAMILY_SETTINGS[k]}
    if family != "dqn":
        foreign["dqn_defaults"] = "sb3" if cfg.dqn_defaults == "minatar" else "minatar"
    assert all(getattr(cfg, k) != v for k, v in foreign.items())
    other = from_preset(spec["preset"], runs=1, models=[MODEL[family]], **{"envs": [ENV[family]], **spec["overrides"], **foreign})
    opts = RunOptions(executor="inline", progress=False)
    for c, d in ((cfg, tmp_path / "a"), (other, tmp_path / "b")):
        assert all(o["status"] == "done" for o in run(c, d, opts))
    a, b = (run_fingerprint(run_dir(d, ENV[family], MODEL[family], 0)) for d in (tmp_path / "a", tmp_path / "b"))
    assert a == b
    assert set(cfg.identity([family])) == set(other.identity([family])) and cfg.identity([family]) == other.identity([family])


def _config(results) -> dict:
    return json.loads((results / "config.json").read_text())


def test_an_a3c_folder_carries_no_dqn_settings_and_a_dqn_model_brings_its_own(tmp_path):
    cfg = from_preset("short", models=["SA3C"], runs=1)
    claim_results(cfg, tmp_path)
    identity = _config(tmp_path)["identity"]
    assert "dqn_defaults" not in identity and "tau" not in identity and "buffer_size" not in identity
    assert identity["lstm_hidden_size"] == cfg.lstm_hidden_size and identity["val_every"] == cfg.val_every
    # settings the folder's models do not read may differ between calls
    claim_results(from_preset("short", models=["SA3C"], runs=1, dqn_defaults="minatar", tau=0.5), tmp_path)
    # a DQN model joins: its family's settings become the folder's, compared from then on
    claim_results(from_preset("short", models=["SA-DQN"], runs=1, buffer_size=500), tmp_path)
    assert _config(tmp_path)["identity"]["buffer_size"] == 500
    with pytest.raises(ConfigMismatch, match="buffer_size: folder has 500, this call 600"):
        claim_results(from_preset("short", models=["SA3C"], runs=1, buffer_size=600), tmp_path)
    with pytest.raises(ConfigMismatch, match="lstm_hidden_size"):
        claim_results(from_preset("short", models=["SA-DQN"], runs=1, buffer_size=500, lstm_hidden_size=8), tmp_path)


def test_a_folder_that_stored_every_familys_settings_reads_as_its_families_settings(tmp_path):
    cfg = from_preset("short", models=["SA3C"], runs=1)
    (tmp_path / "config.json").write_text(json.dumps({"identity": cfg.identity(), "runs": [["saac/CueRecall-v0", "SA3C", 0]]}))
    stored = _config(tmp_path)["identity"]
    claim_results(
        from_preset("short", models=["SA3C"], runs=2, dqn_defaults="minatar"), tmp_path
    )  # a DQN setting: not its identity
    assert _config(tmp_path)["identity"] == stored  # left as written
    with pytest.raises(ConfigMismatch, match="ent_coef"):
        claim_results(from_preset("short", models=["SA3C"], runs=1, ent_coef=0.5), tmp_path)
    assert ProtocolConfig().identity().keys() >= stored.keys()
