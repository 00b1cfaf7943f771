"""``DQNGroup``: ``R`` runs of ``saac.DQN`` (DQN, the greedy control, SA-DQN, NN-DQN) trained
as one batched Q-network; ``QRDQNGroup``: the same for ``saac.QRDQN`` (QRDQN, SA-QRDQN,
NN-QRDQN), one batched quantile network.

Each run's step is SB3's (``OffPolicyAlgorithm.collect_rollouts`` and ``DQN.train``), with the
network's work batched over the runs: the acting forward pass of every run that acts greedily
this step, and each gradient step's target and online passes. What each run draws is its own:
the warm-up's random actions (its action space's generator), the epsilon coin and the replay
indices (its numpy generator: SB3 flips one coin per run, never one for the group), the SA
layer's and NoisyNet's noise (its torch generator), so that a run acts as it would alone. The
loss is each run's own (DQN: its Huber mean; QR-DQN: its quantile Huber loss, sb3-contrib's),
summed over the runs (no run's gradient scaled by ``R``); its gradient is clipped by its own norm
(``max_grad_norm``); one grouped optimizer steps them all.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch
from sb3_contrib.common.utils import quantile_huber_loss
from stable_baselines3.common.preprocessing import preprocess_obs
from stable_baselines3.common.type_aliases import TrainFrequencyUnit
from stable_baselines3.common.utils import polyak_update
from torch import nn
from torch.nn import functional as F

from saac.group.base import OptimizerMap, RunCallbacks, TensorMap, TrainingGroup, check_same, group_modules
from saac.nn.grouped import GroupedNoisyLinear, GroupedStochasticActivation
from saac.policies.dqn import QNoiseMixin, StochasticQNetwork

SHARED_SETTINGS = (
    "learning_starts", "batch_size", "gamma", "tau", "target_update_interval", "gradient_steps", "max_grad_norm",
    "n_envs", "exploration_initial_eps", "exploration_final_eps", "exploration_fraction", "exploration_steps",
    "epsilon_greedy", "optimize_memory_usage", "n_steps", "device",
)  # fmt: skip
"""The settings every run of a group must share (they decide when the group acts, learns and
copies its target)."""


def groupable(model: Any) -> bool:
    """Whether ``model`` (a ``saac.DQN`` or ``saac.QRDQN``) can train in a :class:`DQNGroup` /
    :class:`QRDQNGroup`: one of saac's Q-network (or quantile network) policies."""
    return isinstance(getattr(model, "policy", None), QNoiseMixin)


class GroupedQNetwork:
    """``R`` :class:`saac.policies.dqn.StochasticQNetwork` networks as one (``module``: their
    grouped copy, under the ungrouped names), ``q_values(obs, sample, runs)`` their action values
    ``(R, B, A)`` (QR-DQN's quantiles: ``(R, B, n_quantiles, A)``) from observations
    ``(R, B, ...)``, drawing noise only for the runs ``runs`` (None: all), each from its own
    generator, in the order the ungrouped network draws it."""

    def __init__(self, nets: Sequence[StochasticQNetwork], generators: Sequence[torch.Generator]) -> None:
        net = nets[0]
        self.n_quantiles, self.n_actions = net.n_quantiles, net.n_actions
        self.module = group_modules(nets, generators)
        self.generators = list(generators)
        self.observation_space, self.normalize_images = net.observation_space, net.normalize_images
        self.sa: GroupedStochasticActivation | None = getattr(self.module, "sa", None)
        self.noisy = [m for m in self.module.modules() if isinstance(m, GroupedNoisyLinear)]

    def _features(self, obs: torch.Tensor) -> torch.Tensor:
        m: Any = self.module
        return m.trunk(m.features_extractor(preprocess_obs(obs, self.observation_space, self.normalize_images)))

    def _out(self, q: torch.Tensor) -> torch.Tensor:
        return q if self.n_quantiles is None else q.view(*q.shape[:-1], self.n_quantiles, self.n_actions)

    def action_values(self, q: torch.Tensor) -> torch.Tensor:
        """The action values ``(R, B, A)`` of :meth:`q_values` (QR-DQN: the mean over quantiles)."""
        return q if self.n_quantiles is None else q.mean(dim=-2)

    def q_values(self, obs: torch.Tensor, sample: bool, runs: Sequence[int] | None = None) -> torch.Tensor:
        return self._out(self._head(obs, sample, runs))

    def _head(self, obs: torch.Tensor, sample: bool, runs: Sequence[int] | None) -> torch.Tensor:
        m: Any = self.module
        h = self._features(obs)
        if self.sa is not None:
            sa = self.sa
            if not sample or sa.stochastic == "none" or not sa.noise_enabled:
                return m.head(sa(h, deterministic=True))
            if runs is None:
                return m.head(sa(h))
            eps = h.new_zeros(sa.runs, h.shape[1], sa.noise_features)
            for r in runs:
                eps[r] = torch.randn(h.shape[1], sa.noise_features, generator=self.generators[r], dtype=h.dtype)
            return m.head(sa(h, eps=eps))
        if not sample or not self.noisy[0].noise_enabled:
            on = [layer.noise_enabled for layer in self.noisy]
            for layer in self.noisy:
                layer.noise_enabled = False
            try:
                return m.head(m.hidden(h))
            finally:
                for layer, was in zip(self.noisy, on):
                    layer.noise_enabled = was
        for layer in self.noisy:  # a new draw for every forward pass (Fortunato et al.), layer by layer
            layer.reset_noise(runs)
        return m.head(m.hidden(h))


class DQNGroup(TrainingGroup):
    """``R`` ``saac.DQN`` models of one variant and one set of settings (each with its own env,
    seed and buffer) trained together (see the module docstring); ``randomness[r]`` is run
    ``r``'s generators (:class:`saac.group.RunRandomness`, captured right after its model was
    built or loaded). :meth:`learn` is ``model.learn`` for every model at once
    (:class:`saac.group.base.TrainingGroup`); afterwards every model holds its own parameters,
    target network, optimizer state and counters."""

    default_log_interval: ClassVar[int] = 4
    default_tb_log_name: ClassVar[str] = "DQN"

    @staticmethod
    def _algorithm() -> type:
        from saac.algos.dqn import DQN

        return DQN

    def _check(self, models: list[Any]) -> None:
        algo = self._algorithm()
        for r, m in enumerate(models):
            if type(m) is not algo or not groupable(m):
                raise ValueError(
                    f"model {r} must be a saac.{algo.__name__} with one of saac's policies for it, got {type(m).__name__}"
                )
        check_same(models, ("variant_name",))
        check_same([m.policy for m in models], ("noise", "inference"))
        check_same([m.policy.online for m in models], ("n_quantiles",))
        check_same(models, SHARED_SETTINGS)
        if repr(models[0].train_freq) != repr(models[-1].train_freq) or models[0].train_freq.unit != TrainFrequencyUnit.STEP:
            raise ValueError("a group's runs must share a train_freq counted in steps")

    def _build(self) -> None:
        self._current = True
        gens = [rng.torch for rng in self.randomness]
        pols = [m.policy for m in self.models]
        self.online = GroupedQNetwork([p.online for p in pols], gens)
        self.target = GroupedQNetwork([p.target for p in pols], gens)
        self.online_sample, self.target_sample = pols[0].online.update_sample, pols[0].target.update_sample
        holder = nn.Module()
        holder.add_module(pols[0].online_name, self.online.module)
        self._online_map = TensorMap(self.online.module, [p.online for p in pols])
        self._target_map = TensorMap(self.target.module, [p.target for p in pols])
        max_norm = self.models[0].max_grad_norm
        self._optim = OptimizerMap(holder, pols, [p.optimizer for p in pols], max_norm)
        self._optim.from_runs()

    def _write(self, runs: Sequence[int] | None) -> None:
        """The runs' parameters, target networks and optimizer states into their models."""
        with torch.no_grad():
            self._online_map.to_runs(runs)
            self._target_map.to_runs(runs)
        self._optim.to_runs(runs)

    # --- acting ------------------------------------------------------------------------------
    def _actions(self) -> list[np.ndarray]:
        """Each run's actions for its envs this step, as ``DQN._sample_action`` gives them."""
        out: list[np.ndarray | None] = [None] * self.runs
        greedy = []
        for r, m in enumerate(self.models):
            n = m.env.num_envs
            if m.num_timesteps < m.learning_starts:
                out[r] = np.array([m.action_space.sample() for _ in range(n)])
                continue
            coin = self.randomness[r].numpy.rand()  # DQN.predict's np.random.rand(): one coin for the run's envs
            if coin < m.exploration_rate:
                out[r] = np.array([m.action_space.sample() for _ in range(n)])
            else:
                greedy.append(r)
        if greedy:
            obs = torch.as_tensor(np.stack([np.asarray(m._last_obs) for m in self.models]), device=self.models[0].device)
            with torch.no_grad():
                q = self.online.q_values(obs, sample=True, runs=greedy)
            acts = self.online.action_values(q).argmax(dim=-1).cpu().numpy()
            for r in greedy:
                out[r] = acts[r].reshape(-1)
        return out  # type: ignore[return-value]

    # --- learning ----------------------------------------------------------------------------
    def _train(self, gradient_steps: int) -> None:
        models, batch = self.models, self.models[0].batch_size
        for m in models:  # (no set_training_mode: a group's networks have no dropout or batch norm)
            m._update_learning_rate(m.policy.optimizer)
        self._optim.set_lr(models[0].policy.optimizer.param_groups[0]["lr"])
        losses: list[list[float]] = [[] for _ in models]
        for _ in range(gradient_steps):
            data = []
            for r, m in enumerate(models):
                with self.randomness[r].numpy_randint():  # SB3's replay indices, from the run's numpy generator
                    data.append(m.replay_buffer.sample(batch, env=m._vec_normalize_env))
            obs = torch.stack([d.observations for d in data])
            next_obs = torch.stack([d.next_observations for d in data])
            actions = torch.stack([d.actions for d in data]).long()
            rewards = torch.stack([d.rewards for d in data])
            dones = torch.stack([d.dones for d in data])
            discounts: Any = torch.stack([d.discounts for d in data]) if data[0].discounts is not None else models[0].gamma
            per_run = self._losses(obs, next_obs, actions, rewards, dones, discounts)
            loss = per_run.sum()  # each run's own mean: no run's gradient scaled by R
            for r, v in enumerate(per_run.tolist()):
                losses[r].append(v)
            self._optim.optimizer.zero_grad()
            loss.backward()
            self._optim.optimizer.step()
        for r, m in enumerate(models):
            m._n_updates += gradient_steps
            m.logger.record("train/n_updates", m._n_updates, exclude="tensorboard")
            m.logger.record("train/loss", float(np.mean(losses[r])))

    def _losses(self, obs: torch.Tensor, next_obs: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor,
                dones: torch.Tensor, discounts: Any) -> torch.Tensor:  # fmt: skip
        """Each run's loss ``(R,)`` on its batch (``(R, B, ...)`` each): ``DQN.train``'s Huber mean."""
        with torch.no_grad():
            next_q = self.target.q_values(next_obs, self.target_sample).max(dim=-1).values.unsqueeze(-1)
            target_q = rewards + (1 - dones) * discounts * next_q
        current = torch.gather(self.online.q_values(obs, self.online_sample), dim=-1, index=actions)
        return F.smooth_l1_loss(current, target_q, reduction="none").flatten(1).mean(1)

    def _target_due(self, m: Any) -> bool:
        return m._n_calls % max(m.target_update_interval // m.n_envs, 1) == 0

    def _iterate(self, cbs: RunCallbacks, log_interval: int | None) -> RunCallbacks:
        """One collection phase (``train_freq`` steps of every run) and its gradient steps, as
        ``OffPolicyAlgorithm.learn``'s loop body; a run whose callback returns False leaves the
        group at once (no ``on_rollout_end``, no update: where SB3's loop stops), the others go
        on. Returns the callbacks of the runs that go on."""
        for r in range(self.runs):
            cbs.call(r, "on_rollout_start")
        steps = 0
        while self.models and steps < self.models[0].train_freq.frequency:
            actions = self._actions()
            steps += 1
            due, stopped = False, set()
            for r, m in enumerate(self.models):
                new_obs, rewards, dones, infos = m.env.step(actions[r])
                m.num_timesteps += m.env.num_envs
                step_locals = dict(
                    actions=actions[r], buffer_actions=actions[r], new_obs=new_obs, rewards=rewards, dones=dones, infos=infos
                )
                cbs.callbacks[r].update_locals(step_locals)
                if cbs.call(r, "on_step") is False:
                    stopped.add(r)
                    continue
                m._update_info_buffer(infos, dones)
                m._store_transition(m.replay_buffer, actions[r], new_obs, rewards, dones, infos)
                m._update_current_progress_remaining(m.num_timesteps, m._total_timesteps)
                m._on_step()  # the exploration schedule (and SB3's copy into the run's own, stale, target: the group's follows)
                due = due or self._target_due(m)
                for done in dones:
                    if done:
                        m._episode_num += 1
                        if log_interval is not None and m._episode_num % log_interval == 0:
                            m.dump_logs()
            if due:
                with torch.no_grad():
                    polyak_update(self.online.module.parameters(), self.target.module.parameters(), self.models[0].tau)
            if stopped:
                cbs = self._drop(stopped, cbs)
        if not self.models:
            return cbs
        for r in range(self.runs):
            cbs.call(r, "on_rollout_end")
        m0 = self.models[0]
        if m0.num_timesteps > 0 and m0.num_timesteps > m0.learning_starts:
            gradient_steps = m0.gradient_steps if m0.gradient_steps >= 0 else steps
            if gradient_steps > 0:
                self._train(gradient_steps)
        return cbs


class QRDQNGroup(DQNGroup):
    """``R`` ``saac.QRDQN`` models (QRDQN, SA-QRDQN, NN-QRDQN) of one variant and one set of
    settings trained together, as :class:`DQNGroup`; each run's loss is sb3-contrib's quantile
    Huber loss of quantile regression DQN (Dabney et al. 2018),
    ``sum_i mean_j |tau_i - 1{u_ij < 0}| Huber(u_ij)`` with ``u_ij = T theta_j - theta_i`` and
    ``tau_i = (i + 0.5) / N``, the target ``T theta`` the target network's quantiles of the action
    whose quantiles' mean is the largest (``QRDQN.train``)."""

    default_tb_log_name: ClassVar[str] = "QRDQN"

    @staticmethod
    def _algorithm() -> type:
        from saac.algos.qrdqn import QRDQN

        return QRDQN

    def _losses(self, obs: torch.Tensor, next_obs: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor,
                dones: torch.Tensor, discounts: Any) -> torch.Tensor:  # fmt: skip
        runs, batch = actions.shape[:2]
        n = self.online.n_quantiles
        assert n is not None
        with torch.no_grad():
            next_q = self.target.q_values(next_obs, self.target_sample)  # (R, B, N, A)
            greedy = next_q.mean(dim=2, keepdim=True).argmax(dim=3, keepdim=True).expand(runs, batch, n, 1)
            target = rewards + (1 - dones) * discounts * next_q.gather(dim=3, index=greedy).squeeze(dim=3)
        index = actions[..., None].expand(runs, batch, n, 1)
        current = torch.gather(self.online.q_values(obs, self.online_sample), dim=3, index=index).squeeze(dim=3)
        return torch.stack([quantile_huber_loss(current[r], target[r], sum_over_quantiles=True) for r in range(runs)])


__all__ = ["DQNGroup", "GroupedQNetwork", "QRDQNGroup", "SHARED_SETTINGS", "groupable"]
