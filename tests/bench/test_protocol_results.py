"""What ``saac.bench run`` keeps and reports is what the protocol says (paper section 5.2): the
best checkpoint is the argmax of the validation scores and is the one tested, a resumed run
continues from exactly the saved weights, the deterministic baseline has no value variance, and
Table 3's rows are played under their own inference scheme, MAP being z = mu."""

from __future__ import annotations

import csv
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

import saac
from saac.bench import RunOptions, from_preset, report, run
from saac.bench.runner import read_json, run_dir
from saac.eval import play, probe

INLINE = RunOptions(executor="inline", progress=False)
ENV_KWARGS = {"n_cues": 6, "delay": 3}
SMALL = dict(
    runs=2, frames=16 * 20 * 6, n_envs=16, n_steps=20, val_every=1, val_episodes=4, test_seeds=3, test_episodes=6,
    schemes=["map", "sample", "vote5"], table_scheme="vote5", variance_checkpoints=2, variance_steps=20, vote_states=2,
    lstm_hidden_size=16, head_dim=16, net_arch=[16], neg_log_var=0.0,  # sigma 1: the schemes act differently
)  # fmt: skip
MODELS = ["A3C-LSTM", "SA3C", "SA-A2C"]
ALGO = {"A3C-LSTM": saac.RecurrentA2C, "SA3C": saac.RecurrentA2C, "SA-A2C": saac.A2C}


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> tuple[object, Path]:
    """One small protocol: 2 runs each of the deterministic baseline, SA3C and the feed-forward SA."""
    folder = tmp_path_factory.mktemp("protocol")
    cfg = from_preset("demo", **SMALL, models=MODELS)
    run(cfg, folder, INLINE)
    return cfg, folder


def states(cfg, folder: Path, model: str) -> list[dict]:
    return [read_json(run_dir(folder, cfg.envs[0], model, r) / "state.json") for r in range(cfg.runs)]


def eval_env() -> gym.Env:
    return gym.make("saac/CueRecall-v0", **ENV_KWARGS)


def test_the_best_checkpoint_is_the_argmax_of_the_validation_scores_and_plays_that_score(results):
    cfg, folder = results
    spread = 0
    for m in MODELS:
        for r, state in enumerate(states(cfg, folder, m)):
            scores = [h["val_mean"] for h in state["history"]]
            spread += len(set(scores)) > 1
            top = max(scores)
            # ties go to the later checkpoint (runner.validate keeps the new one when it is >=)
            want = max(i for i, s in enumerate(scores) if s == top)
            best = state["best"]
            assert (best["update"], best["val_mean"]) == (state["history"][want]["update"], top), (m, r, scores, best)
            d = run_dir(folder, cfg.envs[0], m, r)
            assert [p.name for p in (d / "checkpoints").glob("best_*.zip")] == [f"best_{best['update']:08d}.zip"]
            model = ALGO[m].load(d / best["checkpoint"])
            # the saved file is the validated model: MAP on the validation seed gives the recorded score
            replay = play(model, eval_env(), state["validation_seed"], cfg.val_episodes, "map", cfg.max_eval_steps)
            assert float(np.mean(replay)) == best["val_mean"], (m, r, replay, best)
            # and it is the model that was tested (MAP is deterministic: the same scores again)
            tested = [float(np.mean(play(model, eval_env(), s, cfg.test_episodes, "map"))) for s in state["test_seeds"]]
            assert tested == state["tests"]["map"], (m, r, tested, state["tests"]["map"])
    assert spread >= 2, "the validation scores never changed: the argmax checks nothing"


def test_the_deterministic_baseline_has_no_value_variance(results):
    """Fig. 4's signal: A3C-LSTM's 5 activation samples are one and the same (z = mu), so its value
    variance is exactly zero (the value head reads each sample on its own), while SA3C's is far above
    it at every step."""
    cfg, folder = results
    n = cfg.variance_samples
    for r, (base, sa) in enumerate(zip(states(cfg, folder, "A3C-LSTM"), states(cfg, folder, "SA3C"))):
        model = ALGO["A3C-LSTM"].load(run_dir(folder, cfg.envs[0], "A3C-LSTM", r) / base["best"]["checkpoint"])
        p = probe(model, eval_env(), base["validation_seed"], n, 30)
        assert p.values.shape == (len(p.actions), n) and len(p.actions) >= 5
        assert (p.values == p.values[:, :1]).all(), p.values
        assert p.variance.max() == 0.0, p.variance
        # the activations themselves are exactly equal: sampling them from A3C-LSTM returns mu n times
        env, policy = eval_env(), model.policy
        obs, _ = env.reset(seed=base["validation_seed"])
        state, start = None, np.ones(1, dtype=bool)
        for _ in range(len(p.actions)):
            latents = policy.sample_latents(policy.obs_to_tensor(obs)[0], n, state, start)
            assert all(torch.equal(latents[i], latents[0]) for i in range(n))
            action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
            start = np.zeros(1, dtype=bool)
            obs, *_ = env.step(int(action))
        noisy = ALGO["SA3C"].load(run_dir(folder, cfg.envs[0], "SA3C", r) / sa["best"]["checkpoint"])
        q = probe(noisy, eval_env(), sa["validation_seed"], n, 30)
        assert q.variance.min() > 1e-6, q.variance  # sampled z (sigma 1): ~1e-2 here, far above rounding


def test_table3_rows_are_the_per_scheme_test_scores_and_the_schemes_differ(results):
    cfg, folder = results
    rep = report(folder, plots=False)
    rows = list(csv.DictReader((folder / "report" / "table3.csv").open()))
    stochastic = [m for m in MODELS if m != "A3C-LSTM"]
    assert sorted((r["model"], r["scheme"]) for r in rows) == sorted((m, s) for m in stochastic for s in cfg.schemes)
    for m in stochastic:
        tests = [s["tests"] for s in states(cfg, folder, m)]
        assert all(sorted(t) == sorted(cfg.schemes) for t in tests)
        for r, state in enumerate(states(cfg, folder, m)):  # the results folder's per-scheme scores
            lines = (run_dir(folder, cfg.envs[0], m, r) / "test_scores.csv").read_text().splitlines()[1:]
            on_disk = {(name, int(seed)): float(score) for name, seed, score in (x.split(",") for x in lines)}
            assert on_disk == {(n, sd): sc for n, v in state["tests"].items() for sd, sc in zip(state["test_seeds"], v)}
        # a sampled scheme is not MAP replayed: with sigma 1 some run's scores differ from MAP's
        for name in ("sample", "vote5"):
            assert any(t[name] != t["map"] for t in tests), (m, name, tests)
        for name in cfg.schemes:
            per_run = np.array([t[name] for t in tests])  # (runs, test seeds)
            means = per_run.mean(1)
            best = int(np.argmax(means))
            row = next(r for r in rows if r["model"] == m and r["scheme"] == name)
            np.testing.assert_allclose(
                [float(row[k]) for k in ("best_mean", "best_std", "avg_mean", "avg_std")],
                [means[best], per_run[best].std(), means.mean(), means.std()], rtol=0, atol=1e-12,
                err_msg=f"{m} {name}",
            )  # fmt: skip
            assert f"{means[best]:.2f} ± {per_run[best].std():.2f}" in rep.table3
    # Table 2 shows the stochastic models under table_scheme (vote5), the baseline under MAP
    rows2 = {r["model"]: r for r in csv.DictReader((folder / "report" / "table2.csv").open())}
    for m, scheme in (("SA3C", "vote5"), ("SA-A2C", "vote5"), ("A3C-LSTM", "map")):
        per_run = np.array([s["tests"][scheme] for s in states(cfg, folder, m)])
        means = per_run.mean(1)
        best = int(np.argmax(means))
        assert rows2[m]["scheme"] == scheme, rows2[m]
        np.testing.assert_allclose(
            [float(rows2[m][k]) for k in ("best_mean", "best_std", "avg_mean", "avg_std")],
            [means[best], per_run[best].std(), means.mean(), means.std()], rtol=0, atol=1e-12, err_msg=m,
        )  # fmt: skip
        assert f"{means[best]:.2f} ± {per_run[best].std():.2f}" in rep.table2


def greedy_actions(model, seeds: list[int], steps: int = 6) -> list[int]:
    """Greedy actions (``predict(deterministic=True)``) along the episodes of ``seeds``."""
    out = []
    recurrent = isinstance(model, saac.RecurrentA2C)
    for seed in seeds:
        env = eval_env()
        obs, _ = env.reset(seed=seed)
        state, start = None, np.ones(1, dtype=bool)
        for _ in range(steps):
            if recurrent:
                action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
            else:
                action, _ = model.predict(obs, deterministic=True)
            start = np.zeros(1, dtype=bool)
            out.append(int(action))
            obs, _, term, trunc, _ = env.step(int(action))
            if term or trunc:
                obs, _ = env.reset()
                start = np.ones(1, dtype=bool)
    return out


@pytest.mark.parametrize("model_name,twin_name,twin_kwargs", [
    ("SA3C", "A3C-LSTM", {}),  # the recurrent baseline: the same graph with z = mu
    ("SA-A2C", "StochasticActPolicy", {"stochastic": "none"}),  # the feed-forward twin
])  # fmt: skip
def test_map_acts_as_the_same_weights_with_z_equal_to_mu(results, model_name, twin_name, twin_kwargs):
    cfg, folder = results
    state = states(cfg, folder, model_name)[0]
    algo = ALGO[model_name]
    model = algo.load(run_dir(folder, cfg.envs[0], model_name, 0) / state["best"]["checkpoint"])
    kwargs = {
        k: v
        for k, v in model.policy_kwargs.items()
        if k not in ("variant", "stochastic", "neg_log_var", "sigma", "inference", "n_votes")  # what makes the variant
    }
    twin = algo(twin_name, eval_env(), policy_kwargs={**kwargs, **twin_kwargs}, seed=1)
    twin.policy.load_state_dict(model.policy.state_dict())  # strict: the same parameters
    seeds = list(range(100, 120))
    map_actions = greedy_actions(model, seeds)
    assert map_actions == greedy_actions(twin, seeds)
    policy = model.policy
    policy.inference = "sample"  # one sampled activation: the noise now decides some actions
    torch.manual_seed(0)
    sampled = greedy_actions(model, seeds)
    assert sum(a != b for a, b in zip(sampled, map_actions)) > 0, "sigma 1 never changed a greedy action"


class CrashingCue(saac.CueRecall):
    """The cue task; one step raises once ``CrashingCue.crash_at`` steps have run (all instances)."""

    crash_at: int | None = None
    steps = 0

    def step(self, action):
        CrashingCue.steps += 1
        if CrashingCue.crash_at is not None and CrashingCue.steps >= CrashingCue.crash_at:
            CrashingCue.crash_at = None  # once
            raise RuntimeError("the emulator died")
        return super().step(action)


gym.register("saac-test/CrashingCue-v0", entry_point=CrashingCue)


@pytest.mark.parametrize("model_name", ["SA3C", "SA-A2C"])
def test_a_resumed_run_continues_from_exactly_the_saved_weights(tmp_path, monkeypatch, model_name):
    algo = ALGO[model_name]
    entered: list[tuple[int, dict, dict]] = []
    learn = algo.learn

    def spy(self, *args, **kwargs):  # what the run trains from, at every (re)start
        params = {k: v.detach().clone() for k, v in self.policy.state_dict().items()}
        opt = {i: {k: v.clone() if torch.is_tensor(v) else v for k, v in s.items()}
               for i, s in self.policy.optimizer.state_dict()["state"].items()}  # fmt: skip
        entered.append((int(self.num_timesteps), params, opt))
        return learn(self, *args, **kwargs)

    monkeypatch.setattr(algo, "learn", spy)
    cfg = from_preset("demo", **{**SMALL, "runs": 1, "n_envs": 4, "frames": 4 * 20 * 12, "val_every": 3, "val_episodes": 2},
                      models=[model_name], envs=["saac-test/CrashingCue-v0"], env_kwargs=ENV_KWARGS)  # fmt: skip
    CrashingCue.steps, CrashingCue.crash_at = 0, 4 * 20 * 8  # dies during update 8, after the validation at 6
    try:
        with pytest.raises(RuntimeError, match="the emulator died"):
            run(cfg, tmp_path, INLINE)
    finally:
        CrashingCue.crash_at = None
    d = run_dir(tmp_path, cfg.envs[0], model_name, 0)
    before = read_json(d / "state.json")
    assert before["status"] == "training" and before["updates"] == 6 and before["checkpoint"].endswith("last_00000006.zip")
    saved = algo.load(d / before["checkpoint"])
    run(cfg, tmp_path, INLINE)
    after = read_json(d / "state.json")
    assert after["status"] == "done" and after["resumes"] == 1 and after["updates"] == 12
    assert len(entered) == 2
    frames, params, opt = entered[1]
    assert frames == before["frames"] == saved.num_timesteps == 6 * 4 * 20
    want = saved.policy.state_dict()
    assert sorted(params) == sorted(want)
    unequal = [k for k in want if not torch.equal(params[k], want[k])]
    assert not unequal, unequal
    # the optimizer resumes too: Adam's step counts and moments are the checkpoint's
    want_opt = saved.policy.optimizer.state_dict()["state"]
    assert sorted(opt) == sorted(want_opt) and want_opt
    for i, s in want_opt.items():
        for k, v in s.items():
            assert torch.equal(torch.as_tensor(opt[i][k]), torch.as_tensor(v)), (i, k)
    # and those weights are trained ones, not what a fresh model of the same seed starts from
    fresh = entered[0][1]
    assert any(not torch.equal(fresh[k], want[k]) for k in want if want[k].is_floating_point())
