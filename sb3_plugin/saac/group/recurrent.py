"""``RecurrentA2CGroup``: ``R`` runs of ``saac.RecurrentA2C`` (A3C-LSTM, SA3C, FSA3C, HPA3C,
NN-A3C) trained as one batched network.

Each run's rollout and update are ``RecurrentA2C``'s (``collect_rollouts`` with its synchronous
step, ``train``), with the network's work batched over the runs: every rollout step's forward
pass (features, the LSTM from each run's state, zeroed at its episode starts, the head layer
with each run's noise, the policy and value heads), the last values and the update's BPTT
through the ``(T, R, N)`` rollouts. What each run draws is its own, from its own torch
generator in the order the run alone draws it: a step's head noise and the ``Exp(1)`` noise
behind its actions (``RecurrentA2C._draw_step``), the last value's noise, NN-A3C's noise once per
update (the policy's ``set_training_mode(False)`` at a rollout's start). HPA3C's previous sample
``z_{t-1}`` is part of each run's recurrent state, as alone. The env steps, the callbacks, the
reward clipping, the truncation bootstrap and the buffer are each run's own
(``RecurrentA2C._record_step``). The loss is each run's own (``loss_norm``, HPA3C's KL,
``prob_clamp``), summed over the runs (no run's gradient scaled by ``R``); each run's gradient
is clipped by its own norm (``max_grad_norm``) and one grouped Adam steps them all.

Discrete actions only; Dropout-A3C (its dropout units have no grouped layer) and
``async_rollout=True`` train alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar, NamedTuple, cast

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.preprocessing import preprocess_obs
from torch import nn
from torch.distributions import Categorical

from saac.algos.recurrent_a2c.recurrent_a2c import RecurrentA2C, StepOutput
from saac.group.base import OptimizerMap, RunCallbacks, TensorMap, TrainingGroup, check_same, group_modules
from saac.nn import DropoutActivation
from saac.nn.grouped import GroupedHierarchicalPriorActivation, GroupedNoisyLinear, GroupedStochasticActivation
from saac.policies.recurrent import RecurrentState, RecurrentStochasticPolicy

GROUPED_VARIANTS = ("A3C-LSTM", "SA3C", "FSA3C", "HPA3C", "NN-A3C")
"""The variants of ``saac.RecurrentA2C`` a group trains (Dropout-A3C's units have no grouped layer)."""

SHARED_SETTINGS = (
    "variant_name", "n_steps", "n_envs", "gamma", "gae_lambda", "ent_coef", "vf_coef", "max_grad_norm", "clip_reward",
    "loss_norm", "async_rollout", "learning_rate", "device", "observation_space", "action_space",
)  # fmt: skip
"""The algorithm settings every run of a group must share."""

POLICY_SETTINGS = (
    "variant", "lstm_hidden_size", "sa_width", "sigma", "neg_log_var", "crelu", "kl_coef", "net_arch", "activation_fn",
    "factorised", "sigma0", "lstm_init", "prob_clamp", "features_extractor_class", "features_extractor_kwargs",
    "normalize_images", "optimizer_class", "optimizer_kwargs",
)  # fmt: skip
"""The policy settings every run of a group must share (one architecture, one optimizer)."""

NETWORK_PARTS = ("features_extractor", "trunk", "lstm", "head", "action_net", "value_net")
"""The policy's modules, in its order, that the grouped network holds under the same names."""


def _refusal(model: Any) -> str | None:
    """Why ``model`` cannot train in a group (None: it can)."""
    if not isinstance(model, RecurrentA2C):
        return f"model must be a saac.RecurrentA2C, got {type(model).__name__}"
    policy = getattr(model, "policy", None)
    if not isinstance(policy, RecurrentStochasticPolicy):
        return f"model's policy must be a RecurrentStochasticPolicy, got {type(policy).__name__}"
    if policy.variant not in GROUPED_VARIANTS or isinstance(policy.head, DropoutActivation):
        return (
            f"variant must be one of {GROUPED_VARIANTS} to train in a group, got {policy.variant!r} "
            "(its dropout units have no grouped layer); train it alone (group 1)"
        )
    if not isinstance(model.action_space, spaces.Discrete):
        return f"action_space must be Discrete to train in a group, got {model.action_space}; train it alone (group 1)"
    if model.async_rollout:
        return "async_rollout must be False to train in a group (a group steps its runs' envs in turn); train it alone (group 1)"
    if set(policy._modules) != set(NETWORK_PARTS):
        return f"the policy's modules must be {NETWORK_PARTS}, got {tuple(policy._modules)}; train it alone (group 1)"
    return None


def groupable(model: Any) -> bool:
    """Whether ``model`` (a ``saac.RecurrentA2C``) can train in a :class:`RecurrentA2CGroup`."""
    return _refusal(model) is None


class GroupedStep(NamedTuple):
    """One rollout step of every run: actions, values and log-probs ``(R, N)``, the recurrent
    state after the step ``(R, N, ...)`` and the head noise used ``(R, N, width)`` (None if none)."""

    actions: torch.Tensor
    values: torch.Tensor
    log_probs: torch.Tensor
    state: RecurrentState
    eps: torch.Tensor | None


class GroupedRecurrentNetwork(nn.Module):
    """``R`` :class:`saac.policies.recurrent.RecurrentStochasticPolicy` networks as one: the
    policies' modules (:data:`NETWORK_PARTS`) grouped (``saac.group.group_modules``, noise from
    ``generators[r]``) under the ungrouped names, so that its ``state_dict`` and parameters are
    the policy's with a run axis in front. Its methods are the policy's, on tensors with the run
    axis first (a recurrent state's parts ``(R, N, ...)``)."""

    features_extractor: nn.Module
    trunk: nn.Module
    lstm: nn.Module
    head: nn.Module
    action_net: nn.Module
    value_net: nn.Module

    def __init__(self, policies: Sequence[RecurrentStochasticPolicy], generators: Sequence[torch.Generator]) -> None:
        super().__init__()
        for name in NETWORK_PARTS:
            self.add_module(name, group_modules([getattr(p, name) for p in policies], generators))
        p0 = policies[0]
        self.observation_space, self.normalize_images, self.prob_clamp = p0.observation_space, p0.normalize_images, p0.prob_clamp
        self.hierarchical = isinstance(self.head, GroupedHierarchicalPriorActivation)
        self.noisy = [m for m in self.modules() if isinstance(m, GroupedNoisyLinear)]

    def features(self, obs: torch.Tensor) -> torch.Tensor:
        """The features extractor and the trunk on observations ``(R, B, ...)``."""
        return self.trunk(self.features_extractor(preprocess_obs(obs, self.observation_space, self.normalize_images)))

    def recur(self, features: torch.Tensor, state: RecurrentState, episode_starts: torch.Tensor) -> RecurrentState:
        """The LSTM step after zeroing the state of the envs whose episode starts here (``(R, N)``)."""
        keep = (1.0 - episode_starts.float()).unsqueeze(-1).to(state.h.dtype)
        h, c = self.lstm(features, (state.h * keep, state.c * keep))
        return RecurrentState(h, c, state.z * keep)

    def head_step(
        self, state: RecurrentState, eps: torch.Tensor | None
    ) -> tuple[torch.Tensor, RecurrentState, torch.Tensor | None, torch.Tensor | None]:
        """The head layer on the LSTM output: ``(latent, state, kl, eps used)``; ``eps`` None:
        each run draws from its own generator. HPA3C's prior reads ``state.z``, and the new
        sample becomes the next ``z``."""
        if self.hierarchical:
            head = cast(GroupedHierarchicalPriorActivation, self.head)
            out, z, kl = head(state.h, state.z, eps=eps)
            return out, RecurrentState(state.h, state.c, z), kl, head.last_eps
        sa = cast(GroupedStochasticActivation, self.head)
        return sa(state.h, eps=eps), state, None, sa.last_eps

    def step(
        self, obs: torch.Tensor, starts: torch.Tensor, state: RecurrentState, eps: torch.Tensor | None, noise: torch.Tensor
    ) -> GroupedStep:
        """``RecurrentA2C._act`` for every run: actions ``argmax p / q`` with ``q`` the runs'
        ``Exp(1)`` draws ``noise`` ``(R, N, A)``, and the head noise ``eps``."""
        latent, new_state, _, used = self.head_step(self.recur(self.features(obs), state, starts), eps)
        dist = Categorical(logits=self.action_net(latent), validate_args=False)
        actions = torch.argmax(dist.probs / noise, dim=-1)
        return GroupedStep(actions, self.value_net(latent).squeeze(-1), dist.log_prob(actions), new_state, used)

    def value(self, obs: torch.Tensor, state: RecurrentState, starts: torch.Tensor) -> torch.Tensor:
        """``policy.value`` for every run ``(R, N)``, each run's head noise from its own generator."""
        latent = self.head_step(self.recur(self.features(obs), state, starts), None)[0]
        return self.value_net(latent).squeeze(-1)

    def evaluate_sequence(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        episode_starts: torch.Tensor,
        state: RecurrentState,
        eps: torch.Tensor | None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """``policy.evaluate_sequence`` for every run: rollouts ``(R, T, N, ...)`` from their
        initial states, replaying their noise ``(R, T, N, width)``; values, log-probs, entropies
        and HPA3C's KL ``(R, T, N)``."""
        runs, t_len, n_envs = episode_starts.shape
        feats = self.features(obs.reshape(runs, t_len * n_envs, *obs.shape[3:])).reshape(runs, t_len, n_envs, -1)
        feats = feats.transpose(0, 1).contiguous()  # (T, R, N, F): each step's rows in one block
        starts = episode_starts.transpose(0, 1).contiguous()
        acts = actions.transpose(0, 1).contiguous()
        noise = None if eps is None else eps.transpose(0, 1).contiguous()
        values, log_probs, entropies, kls = [], [], [], []
        for t in range(t_len):
            state = self.recur(feats[t], state, starts[t])
            latent, state, kl, _ = self.head_step(state, None if noise is None else noise[t])
            values.append(self.value_net(latent).squeeze(-1))
            logits = self.action_net(latent)
            if self.prob_clamp is None:
                dist = Categorical(logits=logits, validate_args=False)
                log_probs.append(dist.log_prob(acts[t]))
                entropies.append(dist.entropy())
            else:  # the paper code's: log and entropy of the probabilities clamped to [c, 1 - c]
                probs = torch.softmax(logits, dim=-1).clamp(self.prob_clamp, 1.0 - self.prob_clamp)
                logs = probs.log()
                log_probs.append(logs.gather(-1, acts[t].long().unsqueeze(-1)).squeeze(-1))
                entropies.append(-(probs * logs).sum(-1))
            if kl is not None:
                kls.append(kl)
        kl_all = torch.stack(kls, 1) if kls else None
        return torch.stack(values, 1), torch.stack(log_probs, 1), torch.stack(entropies, 1), kl_all


class _RunStepCallback:
    """Run ``r``'s callback as ``RecurrentA2C._record_step`` calls it: its locals as they are,
    its ``on_step`` through :class:`saac.group.base.RunCallbacks` (the run's model written and its
    generators active where the callback reads them)."""

    def __init__(self, cbs: RunCallbacks, r: int) -> None:
        self.cbs, self.r = cbs, r

    def update_locals(self, locals_: dict[str, Any]) -> None:
        self.cbs.callbacks[self.r].update_locals(locals_)

    def on_step(self) -> bool:
        return bool(self.cbs.call(self.r, "on_step"))


def _stack_state(states: Sequence[RecurrentState]) -> RecurrentState:
    return RecurrentState(*(torch.stack(parts) for parts in zip(*states)))


def _stack_runs(parts: dict[int, torch.Tensor], runs: int, fill: float) -> torch.Tensor:
    """The runs' tensors stacked ``(R, ...)``, ``fill`` for a run without one (it has stopped:
    nothing of it is drawn or used)."""
    like = next(iter(parts.values()))
    return torch.stack([parts[r] if r in parts else torch.full_like(like, fill) for r in range(runs)])


def _run_state(state: RecurrentState, r: int) -> RecurrentState:
    return RecurrentState(state.h[r], state.c[r], state.z[r])


def _truncated(dones: np.ndarray, infos: list[dict]) -> bool:
    """Whether ``RecurrentA2C._bootstrap_truncated`` will read the policy for this step."""
    return any(
        done and info.get("terminal_observation") is not None and info.get("TimeLimit.truncated", False)
        for done, info in zip(dones, infos)
    )


class RecurrentA2CGroup(TrainingGroup):
    """``R`` ``saac.RecurrentA2C`` models of one variant and one set of settings (each with its
    own env and seed) trained together (see the module docstring); ``randomness[r]`` is run
    ``r``'s generators (:class:`saac.group.RunRandomness`, captured right after its model was
    built or loaded). :meth:`learn` is ``model.learn`` for every model at once
    (:class:`saac.group.base.TrainingGroup`: SB3's on-policy loop, a rollout, the progress, the
    logs every ``log_interval`` iterations, an update); afterwards every model holds its own
    parameters, noise, optimizer state, recurrent state and counters."""

    default_log_interval: ClassVar[int] = 100
    default_tb_log_name: ClassVar[str] = "RecurrentA2C"

    def _check(self, models: list[Any]) -> None:
        for r, m in enumerate(models):
            why = _refusal(m)
            if why is not None:
                raise ValueError(f"model {r}: {why}")
        check_same(models, SHARED_SETTINGS)
        check_same([m.policy for m in models], POLICY_SETTINGS)

    def _build(self) -> None:
        self._current = True
        pols = [m.policy for m in self.models]
        self.network = GroupedRecurrentNetwork(pols, [rng.torch for rng in self.randomness])
        self._map = TensorMap(self.network, pols)
        self._optim = OptimizerMap(self.network, pols, [p.optimizer for p in pols], self.models[0].max_grad_norm)
        self._optim.from_runs()
        gbufs = dict(self.network.named_buffers())
        runs = [dict(p.named_buffers()) for p in pols]
        self._noise = [(gbufs[name], [b[name] for b in runs]) for name in gbufs]  # NN-A3C's noise, (group, runs)

    def _write(self, runs: Sequence[int] | None) -> None:
        """The runs' parameters, noise and optimizer states into their models."""
        with torch.no_grad():
            self._map.to_runs(runs)
        self._optim.to_runs(runs)

    @torch.no_grad()
    def _noise_from_runs(self) -> None:
        """The models' noise buffers (NN-A3C's, drawn by each run's own policy) into the group's."""
        for grouped, per_run in self._noise:
            torch._foreach_copy_(list(grouped.unbind(0)), per_run)

    # --- the rollout ---------------------------------------------------------------------------
    def _stacked_inputs(self) -> tuple[torch.Tensor, torch.Tensor, RecurrentState]:
        dev = self.models[0].device
        obs = torch.as_tensor(np.stack([np.asarray(m._last_obs) for m in self.models]), device=dev)
        starts = torch.as_tensor(np.stack([m._last_episode_starts for m in self.models]), dtype=torch.float32, device=dev)
        return obs, starts, _stack_state([m._last_state for m in self.models])

    def _collect(self, cbs: RunCallbacks) -> set[int]:
        """The rollout steps of every run (``RecurrentA2C.collect_rollouts`` up to its last
        values); returns the runs whose callback returned False (each stops where it would
        alone: its envs took that step, its buffer is partial, the others go on)."""
        models = self.models
        for r, m in enumerate(models):
            with self.randomness[r].torch_active():
                m.policy.set_training_mode(False)  # NN-A3C's noise of this update, as the run alone draws it
            m.rollout_buffer.reset(m._last_state)
        if self._noise:
            self._noise_from_runs()
        for r in range(self.runs):
            cbs.call(r, "on_rollout_start")
        n_envs = models[0].n_envs
        step_cbs = [_RunStepCallback(cbs, r) for r in range(self.runs)]
        live, stopped = list(range(self.runs)), set()
        for _ in range(models[0].n_steps):
            draws = {}
            for r in live:
                with self.randomness[r].torch_active():
                    draws[r] = models[r]._draw_step(n_envs)
            eps = None
            if draws[live[0]].eps is not None:
                eps = _stack_runs({r: cast(torch.Tensor, d.eps) for r, d in draws.items()}, self.runs, 0.0)
            noise = _stack_runs({r: d.actions for r, d in draws.items()}, self.runs, 1.0)
            obs, starts, state = self._stacked_inputs()
            with torch.no_grad():
                out = self.network.step(obs, starts, state, eps, noise)
            acts_all = out.actions.cpu().numpy()  # the one copy to the host the envs need
            for r in live:
                m = models[r]
                acts = acts_all[r]
                new_obs, rewards, dones, infos = m.env.step(m._env_actions(acts))
                if _truncated(dones, infos):  # the bootstrap reads the run's own policy
                    self.sync([r])
                run_state = _run_state(out.state, r)
                step = StepOutput(
                    out.actions[r], out.values[r], out.log_probs[r], run_state, None if out.eps is None else out.eps[r]
                )
                recorded = m._record_step(
                    m.env, cast(BaseCallback, step_cbs[r]), m.rollout_buffer, step, acts, new_obs, rewards, dones, infos
                )
                m._last_obs, m._last_episode_starts, m._last_state = new_obs, dones, run_state
                if not recorded:
                    stopped.add(r)
            live = [r for r in live if r not in stopped]
            if not live:
                break
        return stopped

    def _finish_rollout(self, cbs: RunCallbacks) -> None:
        """The last values (each run's noise from its own generator), each run's GAE and its
        ``on_rollout_end``."""
        obs, starts, state = self._stacked_inputs()
        with torch.no_grad():
            last = self.network.value(obs, state, starts)
        for r, m in enumerate(self.models):
            dones, last_values, rollout_buffer = m._last_episode_starts, last[r], m.rollout_buffer
            rollout_buffer.compute_returns_and_advantage(last_values, dones, m.gamma, m.gae_lambda)
            cbs.callbacks[r].update_locals(
                dict(self=m, env=m.env, callback=cbs.callbacks[r], rollout_buffer=rollout_buffer,
                     n_rollout_steps=m.n_steps, dones=dones, last_values=last_values)
            )  # fmt: skip
            cbs.call(r, "on_rollout_end")

    # --- the update --------------------------------------------------------------------------
    def _train(self) -> None:
        """``RecurrentA2C.train`` for every run: one grouped BPTT, each run's own loss."""
        models = self.models
        for m in models:
            m.policy.set_training_mode(True)
            m._update_learning_rate(m.policy.optimizer)
        self._optim.set_lr(models[0].policy.optimizer.param_groups[0]["lr"])
        bufs = [m.rollout_buffer for m in models]

        def stacked(name: str) -> torch.Tensor:
            return torch.stack([b.tensor(name) for b in bufs])

        actions = stacked("actions").long()
        eps = None if bufs[0].noise is None else stacked("noise")
        initial = _stack_state([cast(RecurrentState, b.initial_state) for b in bufs])
        values, log_probs, entropy, kl = self.network.evaluate_sequence(
            stacked("obs"), actions, stacked("episode_starts"), initial, eps
        )
        losses, parts = [], []
        for r, (m, buf) in enumerate(zip(models, bufs)):
            loss, part = m._rollout_loss(
                buf, values[r], log_probs[r], entropy[r], None if kl is None else kl[r], where=f" (run {r} of the group)"
            )
            losses.append(loss)
            parts.append(part)
        self._optim.optimizer.zero_grad()
        cast(torch.Tensor, sum(losses)).backward()  # each run's own loss: no run's gradient scaled by R
        self._optim.optimizer.step()  # each run's gradient clipped to max_grad_norm alone
        for r, (m, buf) in enumerate(zip(models, bufs)):
            m._log_update(buf, parts[r], None if kl is None else kl[r])

    # --- the loop ----------------------------------------------------------------------------
    def _iterate(self, cbs: RunCallbacks, log_interval: int | None) -> RunCallbacks:
        """One rollout of every run, the progress and logs, and the update (SB3's on-policy loop
        body); a run whose callback stops it leaves before its last values, its
        ``on_rollout_end`` and the update, where SB3's loop stops."""
        stopped = self._collect(cbs)
        if stopped:
            cbs = self._drop(stopped, cbs)
            if not self.models:
                return cbs
        self._finish_rollout(cbs)
        self._iterations += 1
        for m in self.models:
            m._update_current_progress_remaining(m.num_timesteps, self._total)
            if log_interval is not None and self._iterations % log_interval == 0:
                m.dump_logs(self._iterations)
        self._train()
        return cbs


__all__ = [
    "GROUPED_VARIANTS",
    "GroupedRecurrentNetwork",
    "GroupedStep",
    "NETWORK_PARTS",
    "POLICY_SETTINGS",
    "RecurrentA2CGroup",
    "SHARED_SETTINGS",
    "groupable",
]
