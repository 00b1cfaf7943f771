"""saac's A3C family against an independent plain-PyTorch implementation of the paper's model
and its intended loss (docs/paper-code.md).

The reference below is written from the paper's equations (sections 3, 4.1, 5.2) and a reading of
the public A3C-LSTM code, not from saac's modules: its own layers, its own LSTM step, its own
GAE(gamma, tau), its own loss ``sum_env (policy + 5 value + psi KL) / T`` and its own gradient
clip. saac's weights are copied into it and it replays saac's noise draws; then saac's
``RecurrentA2C`` runs its real ``learn()`` on a real VecEnv and must give the same activations,
logits, values, losses and clipped gradients, update after update, through a rollout in which
one env's episode ends mid-rollout, the gradient norm exceeds the clip and the LSTM state
crosses a rollout boundary. The rollout is float32 (saac's buffer, as SB3's, stores it so):
1e-5 there; the paper-architecture forward runs in float64 as well: 1e-10.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv

from saac import RecurrentA2C

OBS, ACTIONS, TRUNK, LSTM, HEAD = 5, 3, 10, 8, 6
N_STEPS, GAMMA, TAU, ENT, VF, PSI, S = 4, 0.95, 1.0, 0.01, 5.0, 1e-5, 4.0
CLIP = 0.05  # below the gradient norm of every update here (asserted)
LR, ADAM_EPS = 5e-4, 1e-3
ENDS = (3, 50)  # env 0's episode ends at its 3rd step (mid-rollout), env 1's runs on
F32, F64 = 1e-5, 1e-10
VARIANTS = ("A3C-LSTM", "SA3C", "FSA3C", "HPA3C", "NN-A3C")


class Walk(gym.Env):
    """A deterministic episodic task: observations from a fixed generator, reward 1 for the
    action ``t mod 3`` else -1, terminated after ``length`` steps."""

    observation_space = spaces.Box(-3.0, 3.0, (OBS,), np.float32)
    action_space = spaces.Discrete(ACTIONS)

    def __init__(self, length: int) -> None:
        self.length, self.t = length, 0
        self.table = np.random.default_rng(length).standard_normal((64, OBS)).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.t = 0
        return self.table[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        reward = 1.0 if int(action) == self.t % ACTIONS else -1.0
        self.t += 1
        return self.table[self.t % 64], reward, self.t >= self.length, False, {}


# --- the reference ------------------------------------------------------------------------------
def lrelu(x: torch.Tensor) -> torch.Tensor:
    return torch.where(x > 0, x, 0.01 * x)


def crelu(x: torch.Tensor) -> torch.Tensor:
    return torch.cat([torch.clamp(x, min=0), torch.clamp(-x, min=0)], -1)


def lstm_step(w: dict[str, torch.Tensor], x: torch.Tensor, h: torch.Tensor, c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Hochreiter's LSTM with torch's gate order (input, forget, cell, output)."""
    gates = x @ w["W_ih"].T + w["b_ih"] + h @ w["W_hh"].T + w["b_hh"]
    i, f, g, o = gates.chunk(4, -1)
    c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
    return torch.sigmoid(o) * torch.tanh(c), c


class Reference:
    """The A3C family at one step: trunk -> LSTM -> the variant's layer -> heads."""

    def __init__(self, variant: str, w: dict[str, torch.Tensor], conv: bool = False) -> None:
        self.variant, self.w, self.conv = variant, w, conv
        self.sigma = math.exp(-S / 2)

    def trunk(self, obs: torch.Tensor) -> torch.Tensor:
        if not self.conv:
            return lrelu(obs @ self.w["trunk_W"].T + self.w["trunk_b"])
        x = obs
        for k, (stride, pad) in enumerate([(1, 2), (2, 1), (1, 2), (2, 1), (1, 1), (2, 1), (1, 0), (2, 1)]):
            x = lrelu(F.conv2d(x, self.w[f"conv{k}_W"], self.w[f"conv{k}_b"], stride=stride, padding=pad))
        return x.flatten(1)

    def step(
        self, obs: torch.Tensor, h: torch.Tensor, c: torch.Tensor, z_prev: torch.Tensor, eps: torch.Tensor | None
    ) -> dict[str, torch.Tensor]:
        w = self.w
        h, c = lstm_step(w, self.trunk(obs), h, c)
        x, mu = h @ w["x_W"].T + w["x_b"], h @ w["mu_W"].T + w["mu_b"]
        out: dict[str, torch.Tensor] = {"h": h, "c": c, "z": z_prev}
        if self.variant == "HPA3C":  # z ~ N(mu, var), prior N(f_p(CReLU z_{t-1}), sigma^2), analytic KL
            logvar = h @ w["lv_W"].T + w["lv_b"]
            z = mu + torch.exp(logvar / 2) * eps
            prior_mu = crelu(z_prev) @ w["prior_W"].T + w["prior_b"]
            p_logvar = math.log(self.sigma**2)
            out["kl"] = 0.5 * (p_logvar - logvar + (logvar.exp() + (mu - prior_mu) ** 2) / self.sigma**2 - 1).sum(-1)
            out["z"], act = z, crelu(torch.cat([x, z], -1))
        else:
            if self.variant == "SA3C":
                mu = mu + self.sigma * eps
            elif self.variant == "FSA3C":
                x, mu = x + self.sigma * eps[:, : x.shape[1]], mu + self.sigma * eps[:, x.shape[1] :]
            act = lrelu(torch.cat([x, mu], -1))
        if self.variant == "NN-A3C":  # w = mu_w + sigma_w eps_w on both heads
            pi_W, pi_b = w["pi_W"] + w["pi_sW"] * w["pi_eW"], w["pi_b"] + w["pi_sb"] * w["pi_eb"]
            v_W, v_b = w["v_W"] + w["v_sW"] * w["v_eW"], w["v_b"] + w["v_sb"] * w["v_eb"]
        else:
            pi_W, pi_b, v_W, v_b = w["pi_W"], w["pi_b"], w["v_W"], w["v_b"]
        out.update(act=act, logits=act @ pi_W.T + pi_b, value=(act @ v_W.T + v_b).squeeze(-1))
        return out


SAAC_NAMES = {
    "trunk.0.weight": "trunk_W", "trunk.0.bias": "trunk_b", "lstm.weight_ih": "W_ih", "lstm.weight_hh": "W_hh",
    "lstm.bias_ih": "b_ih", "lstm.bias_hh": "b_hh", "head.x.weight": "x_W", "head.x.bias": "x_b", "head.mu.weight": "mu_W",
    "head.mu.bias": "mu_b", "head.logvar.weight": "lv_W", "head.logvar.bias": "lv_b", "head.prior.weight": "prior_W",
    "head.prior.bias": "prior_b", "action_net.weight": "pi_W", "action_net.bias": "pi_b", "value_net.weight": "v_W",
    "value_net.bias": "v_b", "action_net.mu_w": "pi_W", "action_net.mu_b": "pi_b", "action_net.sigma_w": "pi_sW",
    "action_net.sigma_b": "pi_sb", "action_net.eps_w": "pi_eW", "action_net.eps_b": "pi_eb", "value_net.mu_w": "v_W",
    "value_net.mu_b": "v_b", "value_net.sigma_w": "v_sW", "value_net.sigma_b": "v_sb", "value_net.eps_w": "v_eW",
    "value_net.eps_b": "v_eb",
}  # fmt: skip
NOT_TRAINED = ("pi_eW", "pi_eb", "v_eW", "v_eb")


def copy_weights(state: dict[str, torch.Tensor], dtype: torch.dtype = torch.float32) -> dict[str, torch.Tensor]:
    """saac's tensors under the reference's names (the stacked SA layer split into x and mu)."""
    w: dict[str, torch.Tensor] = {}
    for key, t in state.items():
        t = t.detach().clone().to(dtype)
        if key.startswith("features_extractor.cnn."):
            k = int(key.split(".")[2]) // 2
            w[f"conv{k}_{'W' if key.endswith('weight') else 'b'}"] = t
        elif key in ("head.linear.weight", "head.linear.bias"):
            dx = t.shape[0] - t.shape[0] // 2
            suffix = "W" if key.endswith("weight") else "b"
            w[f"x_{suffix}"], w[f"mu_{suffix}"] = t[:dx].clone(), t[dx:].clone()
        else:
            w[SAAC_NAMES[key]] = t
    for name, t in w.items():
        t.requires_grad_(name not in NOT_TRAINED)
    return w


def saac_grads(policy: torch.nn.Module) -> dict[str, torch.Tensor]:
    """saac's gradients after its update, under the reference's names."""
    grads = {k: p.grad for k, p in policy.named_parameters() if p.grad is not None}
    return {k: v for k, v in copy_weights(grads).items() if k not in NOT_TRAINED}


def reference_loss(
    ref: Reference, roll: dict[str, Any], h: torch.Tensor, c: torch.Tensor, z: torch.Tensor, options: bool
) -> dict[str, Any]:
    """The rollout replayed from its initial state: per-step outputs, GAE(gamma, tau) from the
    reference's own values, and the loss sum_env sum_t w_t (-log pi A - beta H + vf/2 (R - V)^2
    + psi KL), w_t = 1/T, or with the paper code's options 1/(length of the episode's piece)
    and probabilities clamped to [1e-6, 1 - 1e-6]."""
    T, N = roll["starts"].shape
    steps = []
    for t in range(T):
        keep = (1.0 - roll["starts"][t]).reshape(-1, 1)
        eps = None if roll["noise"] is None else roll["noise"][t]
        out = ref.step(roll["obs"][t], h * keep, c * keep, z * keep, eps)
        h, c, z = out["h"], out["c"], out["z"]
        steps.append(out)
    keep = (1.0 - roll["last_starts"]).reshape(-1, 1)
    with torch.no_grad():
        last_v = ref.step(roll["last_obs"], h * keep, c * keep, z * keep, roll["last_noise"])["value"]
    values = torch.stack([s["value"] for s in steps])
    # GAE: delta_t = r_t + gamma V_{t+1} (0 past an episode's end) - V_t; A_t = delta_t + gamma tau A_{t+1}
    adv, gae = torch.zeros(T, N), torch.zeros(N)
    for t in reversed(range(T)):
        going_on = 1.0 - (roll["last_starts"] if t == T - 1 else roll["starts"][t + 1])
        next_v = last_v if t == T - 1 else values[t + 1].detach()
        delta = roll["rewards"][t] + GAMMA * next_v * going_on - values[t].detach()
        gae = delta + GAMMA * TAU * going_on * gae
        adv[t] = gae
    returns = adv + values.detach()
    weight = torch.full((T, N), 1.0 / T)
    if options:  # each env's steps cut at its episode starts, each piece divided by its own length
        for n in range(N):
            cuts = [0] + [t for t in range(1, T) if roll["starts"][t, n]] + [T]
            for a, b in itertools.pairwise(cuts):
                weight[a:b, n] = 1.0 / (b - a)
    policy_part, value_part, entropy_part, kl_part = torch.zeros(()), torch.zeros(()), torch.zeros(()), torch.zeros(())
    for t, s in enumerate(steps):
        probs = torch.softmax(s["logits"], -1)
        if options:
            probs = probs.clamp(1e-6, 1 - 1e-6)
        logp = probs.log()
        log_pi = logp.gather(1, roll["actions"][t].long().reshape(-1, 1)).squeeze(1)
        entropy = -(probs * logp).sum(-1)
        policy_part = policy_part + (weight[t] * -log_pi * adv[t]).sum()
        value_part = value_part + (weight[t] * 0.5 * (returns[t] - s["value"]) ** 2).sum()
        entropy_part = entropy_part + (weight[t] * -entropy).sum()
        if "kl" in s:
            kl_part = kl_part + (weight[t] * s["kl"]).sum()
    loss = policy_part + ENT * entropy_part + VF * value_part + PSI * kl_part
    parts = {"policy_loss": policy_part.item(), "value_loss": value_part.item(), "entropy_loss": entropy_part.item()}
    return {"steps": steps, "values": values, "adv": adv, "loss": loss, "parts": parts,
            "state": (h.detach(), c.detach(), z.detach())}  # fmt: skip


# --- saac, recorded -----------------------------------------------------------------------------
class Record(BaseCallback):
    """Each rollout as saac stored it, the weights it was collected with, the activations and
    logits of its update (forward hooks on the heads) and the clipped gradients of the update."""

    def __init__(self) -> None:
        super().__init__()
        self.rollouts: list[dict[str, Any]] = []
        self.train_outputs: list[tuple[torch.Tensor, torch.Tensor, str]] = []

    def _on_training_start(self) -> None:
        policy = self.model.policy

        def hook(name: str):
            def record(module: torch.nn.Module, args: tuple, output: torch.Tensor) -> None:
                if module.training:  # the update's forward, not the rollout's
                    self.train_outputs.append((args[0].detach().clone(), output.detach().clone(), name))

            return record

        policy.action_net.register_forward_hook(hook("logits"))
        policy.value_net.register_forward_hook(hook("value"))

    def _on_rollout_start(self) -> None:
        if self.rollouts:  # the update after the previous rollout has run
            self.rollouts[-1]["grads"] = saac_grads(self.model.policy)
            self.rollouts[-1]["train_outputs"], self.train_outputs = self.train_outputs, []
            self.rollouts[-1]["logged"] = dict(self.model.logger.name_to_value)

    def _on_step(self) -> bool:
        self.rng = torch.get_rng_state()  # at the last step: the generator as the bootstrap value V(s_T) finds it
        return True

    def _on_rollout_end(self) -> None:
        m, buf = self.model, self.model.rollout_buffer
        noise = None if buf.noise is None else torch.as_tensor(buf.noise.copy())
        self.rollouts.append(dict(
            weights={k: v.detach().clone() for k, v in m.policy.state_dict().items()},
            obs=torch.as_tensor(buf.obs.copy()), actions=torch.as_tensor(buf.actions.copy()),
            rewards=torch.as_tensor(buf.rewards.copy()), starts=torch.as_tensor(buf.episode_starts.copy()),
            values=torch.as_tensor(buf.values.copy()), advantages=torch.as_tensor(buf.advantages.copy()),
            noise=noise, initial_state=tuple(t.clone() for t in buf.initial_state),
            last_obs=torch.as_tensor(np.asarray(m._last_obs, np.float32)),
            last_starts=torch.as_tensor(np.asarray(m._last_episode_starts, np.float32)), rng=self.rng,
        ))  # fmt: skip


def run_saac(variant: str, options: bool, seed: int) -> tuple[RecurrentA2C, list[dict[str, Any]]]:
    kw: dict[str, Any] = dict(lstm_hidden_size=LSTM, head_dim=HEAD, net_arch=[TRUNK], neg_log_var=S)
    if variant == "NN-A3C":
        kw.pop("neg_log_var")
    if variant == "HPA3C":
        kw["crelu"] = True
    if options:
        kw.update(lstm_init="torch", prob_clamp=1e-6)
    env = DummyVecEnv([lambda n=n: Walk(n) for n in ENDS])
    model = RecurrentA2C(
        variant, env, learning_rate=LR, n_steps=N_STEPS, gamma=GAMMA, gae_lambda=TAU, ent_coef=ENT, vf_coef=VF,
        max_grad_norm=CLIP, loss_norm="episode" if options else "rollout", policy_kwargs=kw, seed=seed,
    )  # fmt: skip
    record = Record()
    model.learn(2 * N_STEPS * len(ENDS), callback=record, log_interval=10**6)
    record._on_rollout_start()  # the last update's gradients
    return model, record.rollouts


def close(a: torch.Tensor, b: torch.Tensor, tol: float, what: str) -> None:
    assert a.shape == b.shape, f"{what}: shapes {tuple(a.shape)} != {tuple(b.shape)}"
    if a.numel() == 0:
        return
    diff = (a.double() - b.double()).abs().max().item()
    assert diff <= tol * max(1.0, b.double().abs().max().item()), f"{what}: max |diff| {diff:.3g} > {tol}"


@pytest.mark.parametrize("options", [False, True], ids=["saac-defaults", "paper-code-options"])
@pytest.mark.parametrize("variant", VARIANTS)
def test_saac_learn_equals_the_reference_forward_loss_and_gradients(variant: str, options: bool) -> None:
    _, rollouts = run_saac(variant, options, seed=3)
    assert len(rollouts) == 2
    first = rollouts[0]
    assert first["starts"][1:, 0].sum() == 1, "env 0's episode must end mid-rollout"
    w = copy_weights(first["weights"])
    h, c, z = (torch.zeros(len(ENDS), LSTM), torch.zeros(len(ENDS), LSTM),
               torch.zeros(len(ENDS), HEAD // 2 if variant == "HPA3C" else 0))  # fmt: skip
    optimizer = torch.optim.Adam([t for k, t in w.items() if k not in NOT_TRAINED], lr=LR, eps=ADAM_EPS)
    for k, roll in enumerate(rollouts):
        if k:  # the reference's own Adam step, and the state its previous rollout ended in
            for name, t in copy_weights(roll["weights"]).items():
                if name in NOT_TRAINED:  # NoisyNet's noise, drawn afresh for each rollout
                    w[name] = t
                else:
                    close(w[name].detach(), t, F32, f"{variant} {name} after update {k}")
        for mine, theirs, part in zip((h, c, z), roll["initial_state"], ("h", "c", "z")):
            close(mine, theirs, F32, f"{variant} rollout {k}: initial {part} (across the rollout boundary)")
        roll["last_noise"] = None
        if roll["noise"] is not None:  # V(s_T) on a fresh sample (as the paper code's): the next draw of torch's generator
            torch.set_rng_state(roll["rng"])
            roll["last_noise"] = torch.randn(roll["noise"].shape[1:])
        ref = Reference(variant, w)
        out = reference_loss(ref, roll, h, c, z, options)
        close(out["values"].detach(), roll["values"], F32, f"{variant} rollout {k}: the rollout's values")
        close(out["adv"], roll["advantages"], F32, f"{variant} rollout {k}: GAE advantages")
        # the update's activations, logits and values, step by step (hooks on saac's heads)
        logits = [o for o in roll["train_outputs"] if o[2] == "logits"]
        vals = [o for o in roll["train_outputs"] if o[2] == "value"]
        assert len(logits) == N_STEPS and len(vals) == N_STEPS
        for t, s in enumerate(out["steps"]):
            close(s["act"].detach(), logits[t][0], F32, f"{variant} rollout {k} step {t}: activations")
            close(s["logits"].detach(), logits[t][1], F32, f"{variant} rollout {k} step {t}: logits")
            close(s["value"].detach(), vals[t][1].flatten(), F32, f"{variant} rollout {k} step {t}: values")
        optimizer.zero_grad()
        out["loss"].backward()
        trained = {n: t for n, t in w.items() if n not in NOT_TRAINED}
        norm = torch.sqrt(sum((t.grad**2).sum() for t in trained.values()))
        assert norm > CLIP, f"the gradient norm {norm:.3g} must exceed the clip {CLIP} here"
        for t in trained.values():
            t.grad.mul_(CLIP / (norm + 1e-6))
        assert set(roll["grads"]) == set(trained)
        for name, t in trained.items():
            close(t.grad, roll["grads"][name], F32, f"{variant} rollout {k}: clipped gradient of {name}")
        for part, mine in out["parts"].items():  # saac logs each part per env
            theirs = roll["logged"][f"train/{part}"] * len(ENDS)
            assert abs(mine - theirs) <= F32 * max(1.0, abs(mine)), f"{variant} rollout {k}: {part} {theirs} != {mine}"
        optimizer.step()
        h, c, z = out["state"]


@pytest.mark.parametrize("variant", VARIANTS)
def test_paper_architecture_forward_equals_the_reference(variant: str) -> None:
    """The ``paper`` preset's architecture (conv trunk on 3x80x80, LSTMCell(1024, 512), cat[x, z]
    of 1024, HPA3C with CReLU): two recurrent steps of two envs, the second after an episode start
    for env 1, with saac's own noise replayed; float32 to 1e-5, then float64 to 1e-10."""
    torch.manual_seed(0)
    obs_space = spaces.Box(-3.0, 3.0, (3, 80, 80), np.float32)
    kw: dict[str, Any] = {} if variant == "NN-A3C" else dict(neg_log_var=S)
    if variant == "HPA3C":
        kw["crelu"] = True
    policy = RecurrentA2C(variant, _Spaces(obs_space), policy_kwargs=kw, seed=0).policy
    frames = torch.randn(2, 2, 3, 80, 80)
    for dtype, tol in ((torch.float32, F32), (torch.float64, F64)):
        policy = policy.to(dtype)
        ref = Reference(variant, copy_weights(policy.state_dict(), dtype), conv=True)
        obs, starts = frames.to(dtype), torch.tensor([[1.0, 1.0], [0.0, 1.0]], dtype=dtype)
        state = type(policy.initial_state(2))(*(t.to(dtype) for t in policy.initial_state(2)))
        h, c, z = state
        with torch.no_grad():
            for t in range(2):
                # the trunk's forward casts frames to float32: in float64 its layers run on the frames as they are
                feats = policy.features(obs[t]) if dtype == torch.float32 else policy.trunk(policy.features_extractor.cnn(obs[t]))
                out = policy.head_step(policy.recur(feats, state, starts[t]))
                keep = (1.0 - starts[t]).reshape(-1, 1)
                mine = ref.step(obs[t], h * keep, c * keep, z * keep, out.eps)
                what = f"{variant} {dtype} step {t}"
                close(mine["act"], out.latent, tol, f"{what}: activations")
                close(mine["logits"], policy.action_net(out.latent), tol, f"{what}: logits")
                close(mine["value"], policy.value_net(out.latent).flatten(), tol, f"{what}: values")
                if variant == "HPA3C":
                    close(mine["kl"], out.kl, tol, f"{what}: KL")
                state, (h, c, z) = out.state, (mine["h"], mine["c"], mine["z"])


class _Spaces(gym.Env):
    """Only the spaces, for building a model on the paper's frames."""

    action_space = spaces.Discrete(ACTIONS)

    def __init__(self, observation_space: spaces.Box) -> None:
        self.observation_space = observation_space

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[np.ndarray, dict]:
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        return np.zeros(self.observation_space.shape, np.float32), 0.0, True, False, {}


def test_prob_clamp_reads_the_clamped_probabilities_in_the_update() -> None:
    """With one logit far ahead, the exact log-probability of another action is about -50; the
    paper code's clamp makes it log(1e-6) and the entropy that of the clamped probabilities."""
    env = DummyVecEnv([lambda: Walk(50)])
    kw: dict[str, Any] = dict(lstm_hidden_size=LSTM, head_dim=HEAD, net_arch=[TRUNK])
    exact = RecurrentA2C("SA3C", env, n_steps=2, policy_kwargs=kw, seed=0).policy
    clamped = RecurrentA2C("SA3C", env, n_steps=2, policy_kwargs={**kw, "prob_clamp": 1e-6}, seed=0).policy
    clamped.load_state_dict(exact.state_dict())
    for p in (exact, clamped):
        with torch.no_grad():
            p.action_net.weight.zero_()
            p.action_net.bias.copy_(torch.tensor([50.0, 0.0, 0.0]))
    obs, starts = torch.zeros(2, 1, OBS), torch.tensor([[1.0], [0.0]])
    actions, eps = torch.tensor([[1], [0]]), torch.zeros(2, 1, HEAD // 2)
    _, logp_exact, ent_exact, _ = exact.evaluate_sequence(obs, actions, starts, exact.initial_state(1), eps)
    _, logp, ent, _ = clamped.evaluate_sequence(obs, actions, starts, clamped.initial_state(1), eps)
    assert logp_exact[0, 0].item() == pytest.approx(-50.0, abs=1e-3)
    assert logp[0, 0].item() == pytest.approx(math.log(1e-6), rel=1e-6)
    assert logp[1, 0].item() == pytest.approx(math.log(1 - 1e-6), abs=1e-7)  # float32: 1 - 1e-6 rounds
    p = torch.tensor([1 - 1e-6, 1e-6, 1e-6], dtype=torch.float64)
    assert ent[0, 0].item() == pytest.approx(-(p * p.log()).sum().item(), rel=1e-3)  # float32 probabilities
    assert ent_exact[0, 0].item() < 1e-15 < ent[0, 0].item()


def test_lstm_init_torch_keeps_lstmcells_own_init() -> None:
    """``lstm_init="torch"``: weights and biases uniform in +-1/sqrt(h), biases not zero (the
    paper code's); the default's Glorot init has zero biases."""
    env = DummyVecEnv([lambda: Walk(50)])
    kw: dict[str, Any] = dict(lstm_hidden_size=64, head_dim=HEAD, net_arch=[TRUNK])
    theirs = RecurrentA2C("SA3C", env, policy_kwargs={**kw, "lstm_init": "torch"}, seed=0).policy.lstm
    ours = RecurrentA2C("SA3C", env, policy_kwargs=kw, seed=0).policy.lstm
    bound = 1 / math.sqrt(64)
    for name, p in theirs.named_parameters():
        assert p.abs().max().item() <= bound and p.abs().max().item() > 0.9 * bound, name
    assert ours.bias_ih.abs().max().item() == 0.0 and ours.weight_hh.abs().max().item() > bound
    with pytest.raises(ValueError, match="lstm_init must be one of"):
        RecurrentA2C("SA3C", env, policy_kwargs={**kw, "lstm_init": "glorot"})
    with pytest.raises(ValueError, match="prob_clamp"):
        RecurrentA2C("SA3C", env, policy_kwargs={**kw, "prob_clamp": 0.5})
    with pytest.raises(ValueError, match="loss_norm must be one of"):
        RecurrentA2C("SA3C", env, loss_norm="env")
