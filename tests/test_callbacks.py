"""The live TensorBoard probe (``saac.callbacks``): the ``saac/`` scalars land in the event file
of every family's run, and training with the probe gives the parameters it gives without it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

import saac
from saac.callbacks import PROBE_SIZE, ActivationProbe, ProbeBatch, probe_scalars, with_activation_probe

SMALL_RECURRENT = dict(lstm_hidden_size=16, head_dim=16, net_arch=[16])
SMALL_FF = dict(latent_dim=16, net_arch=[16])
VALUE = {"saac/value_variance", "saac/value_variance_max", "saac/policy_disagreement"}
HP = {"saac/hp_sigma_mean", "saac/hp_sigma_min", "saac/hp_sigma_max"}


def saac_scalars(log_dir: Path) -> dict[str, list[float]]:
    """Every ``saac/`` scalar of the one run under ``log_dir``, as TensorBoard reads it."""
    (run,) = [p for p in log_dir.iterdir() if p.is_dir()]
    events = EventAccumulator(str(run))
    events.Reload()
    return {k: [e.value for e in events.Scalars(k)] for k in events.Tags()["scalars"] if k.startswith("saac/")}


def cartpole(n_envs: int = 16):  # 16 envs x 5 steps: the first rollout fills the probe batch (64)
    return make_vec_env("CartPole-v1", n_envs=n_envs, seed=0)


class BeforeEachProbe(BaseCallback):
    """Ahead of the probe in the callback list: at every rollout's end keeps the weights and torch's
    generator as the probe finds them, so that a probe can be recomputed afterwards."""

    def __init__(self) -> None:
        super().__init__()
        self.moments: list[tuple[dict[str, torch.Tensor], torch.Tensor]] = []

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        self.moments.append(({k: v.clone() for k, v in self.model.policy.state_dict().items()}, torch.get_rng_state()))


def recomputed(model, probe: ActivationProbe, moment) -> tuple[np.ndarray, float]:
    """At a probe's moment: ``saac.eval.value_variance`` on the probe batch, and the fraction of
    states whose 5 sampled greedy actions are not all one action, counted state by state."""
    weights, rng = moment
    model.policy.load_state_dict(weights)
    batch = probe.batch
    state = {} if batch.state is None else {"state": batch.state, "episode_start": batch.episode_start}
    torch.set_rng_state(rng)
    variance = saac.value_variance(model, batch.obs, 5, **state)
    torch.set_rng_state(rng)
    with torch.no_grad():
        latents = model.policy.sample_latents(model.policy.obs_to_tensor(batch.obs)[0], 5, **state)
        greedy = torch.stack([model.policy.action_net(z) for z in latents]).argmax(-1).numpy()  # (5, B)
    disagree = sum(len(set(greedy[:, i].tolist())) > 1 for i in range(greedy.shape[1])) / greedy.shape[1]
    return variance, disagree


def test_sa3c_on_cue_recall_logs_value_variance_and_disagreement(tmp_path):
    env = make_vec_env("saac/CueRecall-v0", n_envs=16, seed=0)
    model = saac.RecurrentA2C("SA3C", env, n_steps=5, seed=0, tensorboard_log=str(tmp_path),
                              policy_kwargs=dict(SMALL_RECURRENT, neg_log_var=0.0))  # fmt: skip
    before, probe = BeforeEachProbe(), ActivationProbe(probe_every=2)
    model.learn(16 * 5 * 10, callback=[before, probe])  # 10 iterations: probes after 1, 3, 5, 7, 9
    scalars = saac_scalars(tmp_path)
    assert set(scalars) == VALUE and all(len(v) == 5 for v in scalars.values())
    # each logged scalar is what value_variance and a count of the votes give at that moment
    for k, moment in enumerate(before.moments[::2]):
        variance, disagree = recomputed(model, probe, moment)
        assert scalars["saac/value_variance"][k] == pytest.approx(float(variance.mean()), rel=1e-5)
        assert scalars["saac/value_variance_max"][k] == pytest.approx(float(variance.max()), rel=1e-5)
        assert scalars["saac/policy_disagreement"][k] == pytest.approx(disagree, abs=1e-7)
    assert min(scalars["saac/value_variance"]) > 1e-4  # sigma 1: the 5 sampled values differ
    assert 0.0 < max(scalars["saac/policy_disagreement"]) < 1.0  # some states split the vote, not all


def test_a3c_lstm_logs_a_value_variance_of_exactly_zero(tmp_path):
    model = saac.RecurrentA2C("A3C-LSTM", cartpole(), n_steps=5, seed=0, tensorboard_log=str(tmp_path), probe_every=1,
                              policy_kwargs=SMALL_RECURRENT)  # fmt: skip
    model.learn(16 * 5 * 3)
    scalars = saac_scalars(tmp_path)
    assert scalars["saac/value_variance"] == [0.0] * 3 and scalars["saac/policy_disagreement"] == [0.0] * 3


def test_feed_forward_sa_a2c_logs_the_same_scalars(tmp_path):
    model = saac.A2C("StochasticActPolicy", cartpole(), seed=0, tensorboard_log=str(tmp_path), probe_every=1,
                     policy_kwargs=dict(SMALL_FF, neg_log_var=0.0))  # fmt: skip
    model.learn(16 * 5 * 6)
    scalars = saac_scalars(tmp_path)
    assert set(scalars) == VALUE and len(scalars["saac/value_variance"]) == 6
    assert scalars["saac/value_variance"][-1] > 0


@pytest.mark.parametrize("variant", ["SACER", "NN-ACER"])
def test_the_acer_family_logs_value_variance_and_its_noise(tmp_path, variant):
    model = saac.ACER(variant, cartpole(), n_steps=5, seed=0, replay_start=80, tensorboard_log=str(tmp_path),
                      policy_kwargs=dict(SMALL_FF, neg_log_var=0.0) if variant == "SACER" else SMALL_FF)  # fmt: skip
    before, probe = BeforeEachProbe(), ActivationProbe(probe_every=1)
    model.learn(16 * 5 * 4, callback=[before, probe])
    scalars = saac_scalars(tmp_path)
    assert set(scalars) == (VALUE if variant == "SACER" else VALUE | {"saac/noisy_sigma_abs_mean"})
    assert len(scalars["saac/value_variance"]) == 4
    for k, moment in enumerate(before.moments):
        variance, disagree = recomputed(model, probe, moment)
        assert scalars["saac/value_variance"][k] == pytest.approx(float(variance.mean()), rel=1e-5, abs=1e-12)
        assert scalars["saac/policy_disagreement"][k] == pytest.approx(disagree, abs=1e-7)
    if variant == "SACER":
        assert min(scalars["saac/value_variance"]) > 0  # V = sum pi Q differs over sampled activations
    else:  # NoisyNet's weight noise is fixed between updates: the sampled activations are the same
        assert scalars["saac/value_variance"] == [0.0] * 4


@pytest.mark.parametrize("family", ["recurrent", "feed-forward"])
def test_hp_models_log_their_learned_sigma(tmp_path, family):
    if family == "recurrent":
        model = saac.RecurrentA2C("HPA3C", cartpole(), n_steps=5, seed=0, tensorboard_log=str(tmp_path), probe_every=1,
                                  policy_kwargs=SMALL_RECURRENT)  # fmt: skip
    else:
        model = saac.A2C("StochasticActPolicy", cartpole(), seed=0, tensorboard_log=str(tmp_path), probe_every=1,
                         policy_kwargs=dict(SMALL_FF, stochastic="hp"))  # fmt: skip
    model.learn(16 * 5 * 4)
    scalars = saac_scalars(tmp_path)
    assert set(scalars) == VALUE | HP
    lo, mean, hi = (scalars[f"saac/hp_sigma_{s}"][-1] for s in ("min", "mean", "max"))
    assert 0 < lo < mean < hi  # sigma_t(h) differs across probe states and units
    layer = next(m for m in model.policy.modules() if isinstance(m, saac.nn.HierarchicalPriorActivation))
    assert np.exp(layer.logvar_range[0] / 2) <= lo and hi <= np.exp(layer.logvar_range[1] / 2)


@pytest.mark.parametrize("algo", ["A2C", "NN-A3C"])
def test_noisynet_models_log_their_mean_abs_sigma(tmp_path, algo):
    if algo == "A2C":
        model = saac.A2C("NoisyNetPolicy", cartpole(), seed=0, tensorboard_log=str(tmp_path), probe_every=1,
                         policy_kwargs=SMALL_FF)  # fmt: skip
    else:
        model = saac.RecurrentA2C("NN-A3C", cartpole(), n_steps=5, seed=0, tensorboard_log=str(tmp_path), probe_every=1,
                                  policy_kwargs=SMALL_RECURRENT)  # fmt: skip
    model.learn(16 * 5 * 4)
    scalars = saac_scalars(tmp_path)
    assert "saac/noisy_sigma_abs_mean" in scalars
    expected = torch.cat([p.detach().abs().flatten() for n, p in model.policy.named_parameters() if "sigma_" in n]).mean()
    assert scalars["saac/noisy_sigma_abs_mean"][0] == pytest.approx(0.017, rel=0.05)  # independent noise, sigma0 0.017
    assert scalars["saac/noisy_sigma_abs_mean"][-1] == pytest.approx(float(expected), rel=0.05)
    assert scalars["saac/value_variance"] == [0.0] * len(scalars["saac/value_variance"])  # deterministic activations


def test_sddpg_logs_q_variance_and_action_spread(tmp_path):
    model = saac.DDPG("SDDPG", "Pendulum-v1", seed=0, learning_starts=20, tensorboard_log=str(tmp_path), probe_every=20,
                      policy_kwargs=dict(net_arch=[32, 32], neg_log_var=0.0))  # fmt: skip
    model.learn(120)
    scalars = saac_scalars(tmp_path)
    assert set(scalars) == {"saac/q_variance", "saac/action_std", "saac/behaviour_action_std"}
    assert scalars["saac/action_std"][-1] > 0 and scalars["saac/q_variance"][-1] > 0
    assert scalars["saac/behaviour_action_std"][-1] > 0  # no action noise: the sampled activations alone


@pytest.mark.parametrize("dt,stationary", [(1e-2, 0.365), (1.0, 0.380)])
def test_ddpgs_behaviour_action_std_is_its_ou_noises_stationary_std(tmp_path, dt, stationary):
    noise = OrnsteinUhlenbeckActionNoise(np.zeros(1), 0.2 * np.ones(1), theta=0.15, dt=dt)
    model = saac.DDPG("DDPG", "Pendulum-v1", seed=0, learning_starts=1000, tensorboard_log=str(tmp_path), probe_every=20,
                      action_noise=noise, policy_kwargs=dict(net_arch=[32, 32]))  # fmt: skip
    model.learn(70)  # the probe batch fills at step 64, before any update
    scalars = saac_scalars(tmp_path)
    # the untrained MAP action near 0 plus the noise's stationary marginal (5 draws x 64 states), hardly clipped
    assert scalars["saac/behaviour_action_std"][0] == pytest.approx(stationary, rel=0.12)
    assert set(scalars["saac/action_std"]) == {0.0}  # the activations alone do not vary


def test_no_probe_without_tensorboard_or_when_opted_out(tmp_path):
    for kwargs, expected in [({}, False), ({"tensorboard_log": str(tmp_path)}, True), ({"tensorboard_log": str(tmp_path), "probe": False}, False)]:  # fmt: skip
        model = saac.A2C("StochasticActPolicy", cartpole(), policy_kwargs=SMALL_FF, **kwargs)
        _, callback = model._setup_learn(10, callback=None)
        assert isinstance(callback, CallbackList) == expected
        assert any(isinstance(c, ActivationProbe) for c in getattr(callback, "callbacks", [])) == expected
    model = saac.A2C("StochasticActPolicy", cartpole(), policy_kwargs=SMALL_FF, tensorboard_log=str(tmp_path))
    own = ActivationProbe(probe_every=3)
    model._setup_learn(10, callback=[own])
    assert with_activation_probe(model, [own]) == [own]  # a probe given by the user is not doubled


@pytest.mark.parametrize(
    "make",
    [
        lambda **kw: saac.A2C("StochasticActPolicy", cartpole(), seed=3, policy_kwargs=dict(SMALL_FF, neg_log_var=2.0), **kw),
        lambda **kw: saac.A2C("NoisyNetPolicy", cartpole(), seed=3, policy_kwargs=SMALL_FF, **kw),
        lambda **kw: saac.RecurrentA2C("HPA3C", cartpole(), n_steps=5, seed=3, policy_kwargs=SMALL_RECURRENT, **kw),
        lambda **kw: saac.DDPG("SDDPG", "Pendulum-v1", seed=3, learning_starts=20, policy_kwargs=dict(net_arch=[16, 16]), **kw),
        lambda **kw: saac.DDPG("PN-DDPG", "Pendulum-v1", seed=3, learning_starts=20, policy_kwargs=dict(net_arch=[16, 16]), **kw),
        lambda **kw: saac.DDPG(
            "DDPG", "Pendulum-v1", seed=3, learning_starts=20, defaults="lillicrap", policy_kwargs=dict(net_arch=[16, 16]), **kw
        ),
        lambda **kw: saac.ACER("SACER", cartpole(), n_steps=5, seed=3, replay_start=80, policy_kwargs=SMALL_FF, **kw),
    ],
    ids=["SA-A2C", "NoisyNet-A2C", "HPA3C", "SDDPG", "PN-DDPG", "DDPG-OU", "SACER"],
)
def test_training_with_the_probe_gives_the_same_parameters(tmp_path, make):
    params = []
    for probe in (True, False):
        model = make(tensorboard_log=str(tmp_path / str(probe)), probe=probe, probe_every=1)
        model.learn(400)
        params.append({k: v.clone() for k, v in model.policy.state_dict().items()})
        assert bool(list((tmp_path / str(probe)).rglob("events.*"))) and (probe == bool(saac_scalars(tmp_path / str(probe))))
    assert params[0].keys() == params[1].keys()
    assert all(torch.equal(params[0][k], params[1][k]) for k in params[0])


def test_the_probe_batch_is_fixed_and_sized(tmp_path):
    model = saac.RecurrentA2C("SA3C", cartpole(n_envs=16), n_steps=5, seed=0, policy_kwargs=SMALL_RECURRENT)
    probe = ActivationProbe(probe_every=1)
    model.learn(16 * 5 * 3, callback=probe)
    assert probe.batch is not None and probe.batch.obs.shape == (PROBE_SIZE, 4)
    assert probe.batch.state is not None and probe.batch.state.h.shape == (PROBE_SIZE, 16)
    first = probe.batch
    model.learn(16 * 5, callback=probe, reset_num_timesteps=False)
    assert probe.batch is first and set(probe.last_scalars) == VALUE


def test_probe_settings_are_checked_and_saved(tmp_path):
    with pytest.raises(ValueError, match="probe_every"):
        saac.A2C("StochasticActPolicy", cartpole(), probe_every=0)
    model = saac.PPO("StochasticActPolicy", cartpole(), n_steps=8, batch_size=16, probe=False, policy_kwargs=SMALL_FF)
    assert model.probe_every == 10  # PPO's default: one iteration is n_epochs of updates
    model.probe_every = 7
    model.save(tmp_path / "ppo")
    loaded = saac.PPO.load(tmp_path / "ppo")
    assert (loaded.probe, loaded.probe_every) == (False, 7)
    assert (saac.TD3.probe_every_default, saac.DDPG.probe_every_default, saac.RecurrentA2C.probe_every_default) == (
        1000,
        1000,
        100,
    )


def test_probe_samples_follow_torch_seed_and_leave_the_generator_as_found():
    model = saac.A2C("StochasticActPolicy", cartpole(), policy_kwargs=dict(SMALL_FF, neg_log_var=0.0))
    batch = ProbeBatch(np.stack([model.observation_space.sample() for _ in range(32)]), None, None)
    torch.manual_seed(1)
    before = torch.get_rng_state()
    first = probe_scalars(model.policy, batch)
    assert torch.equal(torch.get_rng_state(), before)
    assert probe_scalars(model.policy, batch) == first  # the same generator state draws the same samples
    torch.manual_seed(2)
    assert probe_scalars(model.policy, batch)["saac/value_variance"] != first["saac/value_variance"]
