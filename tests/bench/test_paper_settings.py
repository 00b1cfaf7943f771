"""The paper's settings in ``saac.bench`` (issue: faithful to the paper): HPA3C with concatenated
ReLU and s = 4 in the ``paper`` preset, per-model policy settings, Freeway's one-sample Table 2
column, per-env trunks, the dropout models, and ``presets`` printing every setting's source."""

from __future__ import annotations

import csv
import math

import gymnasium as gym
import numpy as np
import pytest

from saac.bench import from_preset, report
from saac.bench.__main__ import _protocol, main, parser
from saac.bench.config import PRESETS, TRUNKS, policy_kwargs_of, preset_table, validate
from saac.bench.models import model_spec, variant_of
from saac.bench.protocol import claim_results
from saac.bench.runner import run_dir, write_json
from saac.nn import DropoutActivation, HierarchicalPriorActivation, StochasticActivation
from saac.policies import MinAtarTrunk, PaperConvTrunk

SEAQUEST = "saac/Seaquest-v0"


def build_policy(cfg, model, env_id):
    """The policy a protocol run would train, built from the run's own settings."""
    env = gym.make(env_id)
    spec = model_spec(model)
    variant = variant_of(spec)  # the registry's: the model's policy class and the settings that make it
    kwargs = {**variant.policy_kwargs, **policy_kwargs_of(cfg, spec, env_id)}
    policy = variant.policy(env.observation_space, env.action_space, lambda _: 1e-3, **kwargs)
    env.close()
    return policy


def test_the_paper_presets_hpa3c_has_crelu_and_s_4_while_the_layer_default_stays_6():
    cfg = from_preset("paper")
    hp = build_policy(cfg, "HPA3C", SEAQUEST)
    assert isinstance(hp.head, HierarchicalPriorActivation)
    assert hp.crelu and hp.head.crelu_prior and hp.head.activation == "crelu"
    assert math.isclose(hp.head.prior_logvar, -4.0)  # the prior's variance exp(-s), s = 4
    for model in ("SA3C", "FSA3C"):
        sa = build_policy(cfg, model, SEAQUEST)
        assert isinstance(sa.head, StochasticActivation) and math.isclose(sa.head.sigma, math.exp(-2.0))
        assert not sa.crelu  # CReLU is HPA3C's own setting
    # the layer's own default is the paper code's s = 6; the short preset keeps it
    assert math.isclose(StochasticActivation(4, 8).sigma, math.exp(-3.0))
    short = build_policy(from_preset("short", envs=["saac/CueRecall-v0"]), "SA3C", "saac/CueRecall-v0")
    assert math.isclose(short.head.sigma, math.exp(-3.0))
    assert isinstance(hp.features_extractor, PaperConvTrunk)  # the paper trunk on every game (slim sizes unknown)


def test_per_model_policy_settings_from_the_command_line_win_over_the_common_ones():
    ns = parser().parse_args(
        ["run", "--preset", "paper", "--model-policy-kwargs", '{"SA3C": {"neg_log_var": 2.0}, "HPA3C": {"kl_coef": 0.5}}']
    )
    cfg, _, _ = _protocol(ns)
    assert cfg.model_policy_kwargs == {"SA3C": {"neg_log_var": 2.0}, "HPA3C": {"kl_coef": 0.5}}
    assert policy_kwargs_of(cfg, model_spec("SA3C"), SEAQUEST)["neg_log_var"] == 2.0
    assert policy_kwargs_of(cfg, model_spec("FSA3C"), SEAQUEST)["neg_log_var"] == 4.0
    hp = policy_kwargs_of(cfg, model_spec("HPA3C"), SEAQUEST)
    assert hp["kl_coef"] == 0.5 and "crelu" not in hp  # the command line's mapping replaces the preset's
    assert build_policy(cfg, "SA3C", SEAQUEST).head.sigma == pytest.approx(math.exp(-1.0))


@pytest.mark.parametrize(
    "overrides,message",
    [
        (dict(model_policy_kwargs={"SA4C": {}}), "model_policy_kwargs: a model must be one of"),
        (dict(model_policy_kwargs={"SA3C": 4}), r"model_policy_kwargs\['SA3C'\] must be a dict"),
        (dict(model_policy_kwargs=[1]), "model_policy_kwargs must be a dict"),
        (dict(model_policy_kwargs={"SA3C": {"nope": 1}}), r"model_policy_kwargs\['SA3C'\].*nope"),
        (dict(model_policy_kwargs={"SA3C": {"crelu": "yes"}}), r"model_policy_kwargs\['SA3C'\].*crelu"),
        (dict(env_table_scheme={"saac/CueRecall-v0": "vote7"}), r"env_table_scheme\['saac/CueRecall-v0'\] must be one of"),
        (dict(env_trunk={"saac/CueRecall-v0": "slim"}), r"env_trunk\['saac/CueRecall-v0'\] must be one of"),
    ],
)
def test_bad_per_model_and_per_env_settings_name_the_setting(overrides, message):
    cfg = from_preset("short", **overrides)
    with pytest.raises(ValueError, match=message):
        validate(cfg)


def test_the_trunk_is_chosen_per_env():
    cfg = from_preset("short", envs=["saac/MinAtar-Breakout-v0", "CartPole-v1"], env_kwargs={}, net_arch=None,
                      env_trunk={"saac/MinAtar-Breakout-v0": "minatar"})  # fmt: skip
    validate(cfg)
    assert policy_kwargs_of(cfg, model_spec("SA3C"), "saac/MinAtar-Breakout-v0")["features_extractor_class"] is MinAtarTrunk
    assert "features_extractor_class" not in policy_kwargs_of(cfg, model_spec("SA3C"), "CartPole-v1")
    assert isinstance(build_policy(cfg, "SA3C", "saac/MinAtar-Breakout-v0").features_extractor, MinAtarTrunk)
    assert TRUNKS["paper"] is PaperConvTrunk
    everywhere = from_preset("short", trunk="minatar", env_trunk={"saac/CueRecall-v0": "paper"})
    assert everywhere.trunk_of("saac/MinAtar-Breakout-v0") == "minatar" and everywhere.trunk_of("saac/CueRecall-v0") == "paper"


def test_freeways_table_2_column_is_computed_from_the_one_sample_scores(tmp_path):
    """Two envs in a hand-made folder; Freeway's SA3C cells come from its 'sample' scores, the other
    env's from 'vote5', the baseline's from 'map' everywhere."""
    envs = ["saac/Freeway-v0", "saac/CueRecall-v0"]
    cfg = from_preset("demo", models=["A3C-LSTM", "SA3C"], envs=envs, env_kwargs={}, runs=2, test_seeds=3, schemes=["map", "sample", "vote5"],
                      table_scheme="vote5", env_table_scheme={"saac/Freeway-v0": "sample"})  # fmt: skip
    claim_results(cfg, tmp_path)
    tests = {  # per env, model, run: every scheme's scores, each scheme with distinct values
        (e, m, r): {s: [10.0 * k + r + (i + 1) * 0.1 for i in range(3)] for k, s in enumerate(["map", "sample", "vote5"], 1)}
        for e in envs
        for m in ("A3C-LSTM", "SA3C")
        for r in range(2)
    }
    for (e, m, r), t in tests.items():
        write_json(
            run_dir(tmp_path, e, m, r) / "state.json",
            {"env": e, "model": m, "run": r, "status": "done", "history": [], "tests": t},
        )
    rep = report(tmp_path, plots=False, score_bounds={e: [0.0, 100.0] for e in envs}, reps=50)
    rows = {(row["env"], row["model"]): row for row in csv.DictReader((tmp_path / "report" / "table2.csv").open())}
    assert rows["saac/Freeway-v0", "SA3C"]["scheme"] == "sample"
    assert rows["saac/CueRecall-v0", "SA3C"]["scheme"] == "vote5"
    assert rows["saac/Freeway-v0", "A3C-LSTM"]["scheme"] == "map"
    for (e, m), row in rows.items():
        want = [float(np.mean(tests[e, m, r][row["scheme"]])) for r in range(2)]
        assert float(row["avg_mean"]) == pytest.approx(np.mean(want))
        assert float(row["best_mean"]) == pytest.approx(max(want))
    assert "On saac/Freeway-v0: Stochastic-activation models act on one sampled activation" in rep.table2
    # the aggregate reads the same per-env scheme
    scores = {
        (r["env"], r["model"], r["run"]): float(r["score"])
        for r in csv.DictReader((tmp_path / "report" / "aggregate_scores.csv").open())
    }
    assert scores["saac/Freeway-v0", "SA3C", "1"] == pytest.approx(np.mean(tests["saac/Freeway-v0", "SA3C", 1]["sample"]))
    assert scores["saac/CueRecall-v0", "SA3C", "1"] == pytest.approx(np.mean(tests["saac/CueRecall-v0", "SA3C", 1]["vote5"]))
    assert "SA3C: saac/Freeway-v0: sample; saac/CueRecall-v0: vote5" in rep.aggregate
    assert PRESETS["paper"]["env_table_scheme"] == {"saac/Freeway-v0": "sample"}


def test_a_folder_written_before_a_setting_existed_still_resumes(tmp_path):
    cfg = from_preset("short")
    claim_results(cfg, tmp_path)
    import json

    saved = json.loads((tmp_path / "config.json").read_text())
    for key in ("model_policy_kwargs", "env_table_scheme", "env_trunk"):
        del saved["identity"][key]
    (tmp_path / "config.json").write_text(json.dumps(saved))
    claim_results(cfg, tmp_path)  # the missing settings count as their defaults
    with pytest.raises(ValueError, match="model_policy_kwargs"):
        claim_results(from_preset("short", model_policy_kwargs={"SA3C": {"crelu": True}}), tmp_path)


@pytest.mark.parametrize("model,layer", [("Dropout-A3C", "head"), ("Dropout-A2C", "sa")])
def test_the_dropout_models_train_in_the_protocol_and_map_is_the_expectation(model, layer):
    cfg = from_preset("short", envs=["saac/CueRecall-v0"])
    policy = build_policy(cfg, model, "saac/CueRecall-v0")
    unit = getattr(policy, layer)
    assert isinstance(unit, DropoutActivation) and unit.p == 0.1
    assert model_spec(model).stochastic_activation
    cfg2 = from_preset("short", envs=["saac/CueRecall-v0"], model_policy_kwargs={model: {"dropout_rate": 0.4}})
    validate(cfg2)
    assert getattr(build_policy(cfg2, model, "saac/CueRecall-v0"), layer).p == 0.4


def test_presets_prints_every_setting_with_its_source(capsys):
    assert main(["presets", "paper", "minatar"]) == 0
    out = capsys.readouterr().out
    assert "preset 'paper'" in out and "preset 'minatar'" in out and "preset 'short'" not in out
    rows = preset_table("paper")
    by_name = {name: (value, source) for name, value, source in rows}
    assert by_name["neg_log_var"][0] == 4.0 and by_name["neg_log_var"][1].startswith("paper code (s = 4 in its published runs")
    assert by_name["model_policy_kwargs"][0] == {"HPA3C": {"crelu": True}}
    assert "appendix we do not have" in by_name["env_trunk"][1]
    assert by_name["learning_rate"] == (5e-4, "paper code (its public A3C-LSTM code)")
    assert by_name["frames"][1].startswith("unused")
    for name, _, source in rows:
        assert f"  {name:<20} " in out and source in out
    assert main(["presets", "nope"]) == 2
    assert "preset must be one of" in capsys.readouterr().err
