"""``saac.RecurrentA2C``: synchronous batched A2C with an LSTM (paper section 3), the training
algorithm of the A3C-LSTM family, which SB3 and sb3-contrib lack."""

from __future__ import annotations

import math
from typing import Any, ClassVar, NamedTuple, Unpack, cast

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.distributions import CategoricalDistribution
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import explained_variance, obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs

from saac import validation
from saac.algos.own_policy import LoopSettings, OwnPolicyAlgorithm
from saac.defaults import PAPER_A3C
from saac.envs.vec import GroupSteppingVecEnv
from saac.nn import DropoutActivation, HierarchicalPriorActivation
from saac.noise_replay import NoiseStore
from saac.policies.recurrent import RECURRENT_FAMILY, RecurrentState, RecurrentStochasticPolicy
from saac.registry import Variants
from saac.resume import RolloutResumableMixin


class SequenceBuffer:
    """One rollout of ``n_steps`` x ``n_envs`` kept in time order (for BPTT), with the noise
    behind each action and the recurrent state at the rollout's start."""

    def __init__(
        self, n_steps: int, n_envs: int, obs_shape: tuple[int, ...], action_shape: tuple[int, ...], device: torch.device
    ) -> None:
        self.n_steps, self.n_envs, self.device = n_steps, n_envs, device
        self.obs = np.zeros((n_steps, n_envs, *obs_shape), np.float32)
        self.actions = np.zeros((n_steps, n_envs, *action_shape), np.float32)
        self.rewards = np.zeros((n_steps, n_envs), np.float32)
        self.episode_starts = np.zeros((n_steps, n_envs), np.float32)
        self.values = np.zeros((n_steps, n_envs), np.float32)
        self.log_probs = np.zeros((n_steps, n_envs), np.float32)
        self.advantages = np.zeros((n_steps, n_envs), np.float32)
        self.returns = np.zeros((n_steps, n_envs), np.float32)
        self._noise = NoiseStore(n_steps, n_envs)
        self.initial_state: RecurrentState | None = None
        self.pos = 0

    @property
    def noise(self) -> np.ndarray | None:
        """The noise behind each action, ``(n_steps, n_envs, width)``, or None if none was sampled."""
        return self._noise.data

    def reset(self, initial_state: RecurrentState) -> None:
        self.pos = 0
        self._noise.reset()
        self.initial_state = initial_state.detach()  # truncated BPTT: no gradient across rollouts

    def add(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        starts: np.ndarray,
        values: torch.Tensor,
        log_probs: torch.Tensor,
        eps: torch.Tensor | None,
    ) -> None:
        t = self.pos
        self.obs[t] = np.asarray(obs, np.float32).reshape(self.obs.shape[1:])
        self.actions[t] = np.asarray(actions, np.float32).reshape(self.actions.shape[1:])
        self.rewards[t], self.episode_starts[t] = rewards, starts
        self.values[t] = values.cpu().numpy()
        self.log_probs[t] = log_probs.cpu().numpy()
        self._noise.put(t, eps)
        self.pos += 1

    def compute_returns_and_advantage(
        self, last_values: torch.Tensor, dones: np.ndarray, gamma: float, gae_lambda: float
    ) -> None:
        """GAE(gamma, tau): A_t = sum_k (gamma tau)^k delta_{t+k}; returns = A + V."""
        last = last_values.cpu().numpy()
        gae = 0.0
        for t in reversed(range(self.n_steps)):
            not_done = 1.0 - (dones.astype(np.float32) if t == self.n_steps - 1 else self.episode_starts[t + 1])
            next_v = last if t == self.n_steps - 1 else self.values[t + 1]
            delta = self.rewards[t] + gamma * next_v * not_done - self.values[t]
            gae = delta + gamma * gae_lambda * not_done * gae
            self.advantages[t] = gae
        self.returns[:] = self.advantages + self.values

    def tensor(self, name: str) -> torch.Tensor:
        return torch.as_tensor(getattr(self, name), device=self.device)


def _obs_tensor(obs: VecEnvObs | None, device: torch.device) -> torch.Tensor:
    """A batch of observations as one tensor (this family takes Box observations, no Dict or tuple)."""
    return cast(torch.Tensor, obs_as_tensor(cast(np.ndarray, obs), device))


class StepDraws(NamedTuple):
    """The randomness of one rollout step for all envs, drawn at once in the shapes and order the
    units and SB3's samplers draw it: the head's noise (None if it draws none) and the action
    sampler's (``Exp(1)`` per logit for discrete actions, ``N(0, 1)`` per dimension for Box). Any
    split of the batch that slices these rows acts with the noise the whole batch would have."""

    eps: torch.Tensor | None
    actions: torch.Tensor


class StepOutput(NamedTuple):
    """One rollout step of some envs: actions, values, log-probs, the recurrent state after the
    step and the head noise used (None if none)."""

    actions: torch.Tensor
    values: torch.Tensor
    log_probs: torch.Tensor
    state: RecurrentState
    eps: torch.Tensor | None

    @staticmethod
    def cat(parts: list[StepOutput]) -> StepOutput:
        """The steps of consecutive env ranges as one step of all of them."""
        eps = None if parts[0].eps is None else torch.cat([p.eps for p in parts if p.eps is not None])
        state = RecurrentState(*(torch.cat(column) for column in zip(*(p.state for p in parts))))
        actions, values, log_probs = (torch.cat(column) for column in zip(*((p.actions, p.values, p.log_probs) for p in parts)))
        return StepOutput(actions, values, log_probs, state, eps)


def _rows(state: RecurrentState, rows: slice | torch.Tensor) -> RecurrentState:
    """The recurrent state of the envs ``rows`` (a slice, or a tensor of env indices)."""
    return RecurrentState(state.h[rows], state.c[rows], state.z[rows])


LOSS_NORMS = ("rollout", "episode")
"""How ``RecurrentA2C`` divides the rollout's summed loss: ``"rollout"`` (default) by ``T``, the
rollout's length, for every env; ``"episode"``, the paper code's, each env's steps by the length
of its piece of an episode in this rollout (an episode that ends at step k of the rollout is
divided by k, the steps after its reset by their own count)."""


def episode_weights(episode_starts: torch.Tensor) -> torch.Tensor:
    """``1 / n`` per step for ``loss_norm="episode"``: the rollout ``(T, N)`` cut at the episode
    starts after its first step, ``n`` the length of the piece a step is in."""
    cuts = episode_starts.clone()
    cuts[0] = 0
    piece = torch.cumsum(cuts, dim=0).long()  # (T, N): which piece of its env's rollout a step is in
    lengths = torch.zeros_like(episode_starts).scatter_add_(0, piece, torch.ones_like(episode_starts))
    return 1.0 / lengths.gather(0, piece)


class RecurrentA2C(RolloutResumableMixin, OwnPolicyAlgorithm):
    """Synchronous batched A2C with an LSTM, the paper's A3C-LSTM training (section 3).

    ``n_envs`` environments step together for ``n_steps`` (t_max) steps; the update runs
    truncated BPTT through the rollout from its starting recurrent state (carried across updates,
    reset per env at episode starts, detached at the rollout boundary), replaying the noise of
    the rollout. Loss, as the paper code's ``(policy + 5 value) / T`` summed over the envs:
    ``sum(-log pi(a|s) A - ent_coef H + vf_coef 0.5 (R - V)^2 + kl_coef KL) / T`` (KL for HPA3C),
    with GAE(gamma, gae_lambda) advantages; the value loss trains the LSTM and the trunk (they are
    shared). The sum over envs keeps the gradient's scale that Adam's eps 1e-3 and the clip 40
    were tuned for. Gradient norm clipped to ``max_grad_norm``; Adam.
    Defaults are the paper code's (``saac.paper.PAPER_A3C``). Where they differ from SB3's A2C:

    ======================  ==============================  ===============================
    argument                RecurrentA2C (the paper)        stable_baselines3.A2C
    ======================  ==============================  ===============================
    ``learning_rate``       5e-4                            7e-4
    ``n_steps``             20 (t_max)                      5
    ``gamma``               0.95                            0.99
    ``ent_coef``            0.01                            0.0
    ``vf_coef``             5.0                             0.5
    ``max_grad_norm``       40.0                            0.5
    optimizer               Adam, eps 1e-3 (policy's)       RMSprop, alpha 0.99, eps 1e-5
    loss reduction          sum over envs, / T              mean over the batch
    ``clip_reward``         None (the paper: 1 on Atari)    (no such argument)
    ``use_sde``             not available                   False
    ======================  ==============================  ===============================

    :param policy: a variant name (``"A3C-LSTM"``, ``"SA3C"``, ``"FSA3C"``, ``"HPA3C"``,
        ``"NN-A3C"``) or a ``RecurrentStochasticPolicy`` subclass.
    :param clip_reward: clip rewards to ``[-clip_reward, clip_reward]`` for the update (the paper: 1
        on Atari), or None.
    :param loss_norm: ``"rollout"`` (default: each env's summed loss divided by ``n_steps``) or
        ``"episode"`` (the paper code's: an episode's piece of the rollout divided by its own
        length; ``LOSS_NORMS``).
    :param async_rollout: step half of the envs while the network computes the other half's
        actions (EnvPool's async mode): the env must step in groups
        (``saac.envs.vec.GroupSteppingVecEnv``, e.g. ``saac.GroupedSubprocVecEnv`` with
        ``n_workers >= 2``). Each env sees exactly the trajectory of the synchronous rollout: the
        step's noise is drawn for all envs at once and sliced (``StepDraws``). A callback that
        stops the rollout at step k finds the envs' step k + 1 already in flight: it lands (and
        counts), so that a next ``learn`` goes on as a synchronous run stopped at step k + 1 does
        (both keep the envs and the last observation in step).
    :param settings: SB3's loop settings as SB3's A2C takes them (``tensorboard_log``,
        ``policy_kwargs``, ``seed``, ``device``, ...) and the live probe's: ``probe`` (with a
        ``tensorboard_log``, log the ``saac/`` scalars: value variance, policy disagreement,
        HPA3C's sigma, NoisyNet's |sigma|; ``saac.callbacks``; False: off) and ``probe_every``
        (iterations, rollout + update, between probes; default 100).
    """

    policy_aliases: ClassVar[dict[str, type]] = {
        c.__name__: c for c in (RecurrentStochasticPolicy, *(v.policy for v in RECURRENT_FAMILY))
    }
    variants: ClassVar[Variants] = RECURRENT_FAMILY
    DEFAULTS_NOTE: ClassVar[str] = "none: the paper's A3C-LSTM settings in the signature (`saac.defaults.PAPER_A3C`)"
    policy_base: ClassVar[type[BasePolicy]] = RecurrentStochasticPolicy
    policy: RecurrentStochasticPolicy  # type: ignore[assignment]  # the family's own (SB3 types an ActorCriticPolicy)
    rollout_buffer: SequenceBuffer  # type: ignore[assignment]

    def __init__(
        self,
        policy: str | type[RecurrentStochasticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = PAPER_A3C.learning_rate,
        n_steps: int = PAPER_A3C.n_steps,
        gamma: float = PAPER_A3C.gamma,
        gae_lambda: float = PAPER_A3C.gae_lambda,
        ent_coef: float = PAPER_A3C.ent_coef,
        vf_coef: float = PAPER_A3C.vf_coef,
        max_grad_norm: float = PAPER_A3C.max_grad_norm,
        clip_reward: float | None = None,
        async_rollout: bool = False,
        loss_norm: str = "rollout",
        _init_setup_model: bool = True,
        **settings: Unpack[LoopSettings],
    ) -> None:
        if clip_reward is not None:
            clip_reward = validation.number("clip_reward", clip_reward, low=0.0, low_open=True)
        super().__init__(
            policy, env, learning_rate, n_steps, gamma, gae_lambda, ent_coef, vf_coef, max_grad_norm,
            supported_action_spaces=(spaces.Discrete, spaces.Box), **settings,
        )  # fmt: skip
        self.clip_reward = clip_reward
        self.loss_norm = validation.choice("loss_norm", loss_norm, LOSS_NORMS)
        self.async_rollout = validation.boolean("async_rollout", async_rollout)
        if self.async_rollout and self.env is not None:
            self._async_halves(self.env)  # refuse an env that cannot step in groups now, not at learn()
        self._last_state: RecurrentState | None = None
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        self._build_policy()
        # conv weights in channels_last: oneDNN's convolutions then run the paper's trunk about
        # twice as fast on CPU, forward and backward (benchmarks/atari_throughput.py); 2-d layers are untouched
        self.policy.features_extractor.to(memory_format=torch.channels_last)
        action_shape = () if isinstance(self.action_space, spaces.Discrete) else self.action_space.shape
        self.rollout_buffer = SequenceBuffer(self.n_steps, self.n_envs, self.observation_space.shape, action_shape, self.device)  # type: ignore[arg-type]  # gymnasium types shape as optional
        self._last_state = self.policy.initial_state(self.n_envs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_last_state"]

    # --- the training state (saac.resume): the recurrent state the next rollout starts from
    def _extra_training_state(self) -> dict[str, Any]:
        return {"last_state": None if self._last_state is None else tuple(x.detach().cpu().numpy() for x in self._last_state)}

    def _set_extra_training_state(self, state: dict[str, Any]) -> None:
        if state["last_state"] is not None:
            self._last_state = RecurrentState(*(torch.as_tensor(x, device=self.device) for x in state["last_state"]))

    def _async_halves(self, env: VecEnv) -> tuple[list[int], list[int]]:
        """The env's step groups in two halves of about equal env counts (``async_rollout``)."""
        groups = env.step_groups if isinstance(env, GroupSteppingVecEnv) else []
        if len(groups) < 2:
            raise ValueError(
                "async_rollout=True needs a VecEnv that steps its envs in at least two groups "
                "(saac.envs.vec.GroupSteppingVecEnv, e.g. saac.GroupedSubprocVecEnv with n_workers >= 2), "
                f"got {type(env).__name__} with {len(groups)} group(s); use async_rollout=False for this env"
            )
        ends = np.cumsum([len(g) for g in groups])
        k = int(np.argmin(np.abs(ends[:-1] - env.num_envs / 2))) + 1
        return list(range(k)), list(range(k, len(groups)))

    def _draw_step(self, n_envs: int) -> StepDraws:
        """The step's noise for all envs (see ``StepDraws``); torch's generator, on the device."""
        head, dev = self.policy.head, self.device
        eps = None
        if head.noise_enabled:
            if isinstance(head, DropoutActivation):  # the unit's own draw: a Bernoulli(1 - p) mask
                eps = torch.empty(n_envs, head.noise_features, device=dev).bernoulli_(1.0 - head.p)
            elif isinstance(head, HierarchicalPriorActivation):
                eps = torch.randn(n_envs, head.z_features, device=dev)
            elif head.noise_features:
                eps = torch.randn(n_envs, head.noise_features, device=dev)
        if isinstance(self.action_space, spaces.Discrete):  # torch.multinomial(probs, 1) draws Exp(1) per logit
            return StepDraws(eps, torch.empty(n_envs, int(self.action_space.n), device=dev).exponential_())
        return StepDraws(eps, torch.randn(n_envs, int(np.prod(cast(tuple[int, ...], self.action_space.shape))), device=dev))

    def _act(self, obs: np.ndarray, state: RecurrentState, starts: np.ndarray, draws: StepDraws, rows: slice) -> StepOutput:
        """``policy.act`` on the envs ``rows``, with their rows of the step's draws (no grad)."""
        policy = self.policy
        starts_t = torch.as_tensor(starts, dtype=torch.float32, device=self.device)
        rec = policy.recur(policy.features(_obs_tensor(obs, self.device)), state, starts_t)
        out = policy.head_step(rec, eps=None if draws.eps is None else draws.eps[rows])
        dist = policy.distribution(out.latent)
        noise = draws.actions[rows]
        if isinstance(dist, CategoricalDistribution):  # argmax p / q, q ~ Exp(1): what torch.multinomial(p, 1) computes
            actions = torch.argmax(dist.distribution.probs / noise, dim=-1)
        else:  # Normal.rsample: mean + std * N(0, 1)
            actions = dist.distribution.mean + dist.distribution.stddev * noise
        return StepOutput(actions, policy.value_net(out.latent).flatten(), dist.log_prob(actions), out.state, out.eps)

    def _env_actions(self, acts: np.ndarray) -> np.ndarray:
        if isinstance(self.action_space, spaces.Box):
            return np.clip(acts, self.action_space.low, self.action_space.high)
        return acts

    def _bootstrap_truncated(self, rewards: np.ndarray, dones: np.ndarray, infos: list[dict], state: RecurrentState) -> None:
        """Add ``gamma V(s_T)`` to the reward of episodes a time limit cut, ``V`` of their last
        observation under the MAP activation (no draw: the noise stream does not depend on
        which envs were cut, so the async rollout keeps the synchronous one's)."""
        cut = [i for i, done in enumerate(dones) if done and infos[i].get("terminal_observation") is not None
               and infos[i].get("TimeLimit.truncated", False)]  # fmt: skip
        if not cut:
            return
        obs = cast(torch.Tensor, self.policy.obs_to_tensor(np.stack([infos[i]["terminal_observation"] for i in cut]))[0])
        rows = _rows(state, torch.as_tensor(cut, device=self.device))
        with torch.no_grad():
            rec = self.policy.recur(self.policy.features(obs), rows, torch.zeros(len(cut), device=self.device))
            values = self.policy.value_net(self.policy.head_step(rec, deterministic=True).latent).flatten()
        rewards[cut] += self.gamma * values.cpu().numpy()

    def _record_step(
        self, env: VecEnv, callback: BaseCallback, rollout_buffer: SequenceBuffer, step: StepOutput, acts: np.ndarray,
        new_obs: np.ndarray, rewards: np.ndarray, dones: np.ndarray, infos: list[dict],
    ) -> bool:  # fmt: skip
        """SB3's per-step bookkeeping once every env has stepped: callbacks (``_last_obs`` and
        ``_last_state`` are still the step's inputs), episode infos, reward clipping, the
        truncation bootstrap and the buffer. ``acts``: the step's actions, already on the host."""
        actions, values, log_probs = step.actions, step.values, step.log_probs  # for callback.locals
        self.num_timesteps += env.num_envs
        callback.update_locals(locals())
        if not callback.on_step():
            return False
        self._update_info_buffer(infos, dones)
        rewards = rewards.astype(np.float32)
        if self.clip_reward is not None:  # the env's reward only: a truncation's bootstrap below stays whole
            rewards = np.clip(rewards, -self.clip_reward, self.clip_reward)
        self._bootstrap_truncated(rewards, dones, infos, step.state)
        # as SB3's collect_rollouts: _setup_learn has set both, and the observations are one array
        obs, starts = cast(np.ndarray, self._last_obs), cast(np.ndarray, self._last_episode_starts)
        rollout_buffer.add(obs, acts, rewards, starts, values, log_probs, step.eps)
        return True

    def collect_rollouts(self, env: VecEnv, callback: BaseCallback, rollout_buffer: SequenceBuffer, n_rollout_steps: int) -> bool:  # type: ignore[override]
        assert self._last_obs is not None and self._last_state is not None
        self.policy.set_training_mode(False)
        rollout_buffer.reset(self._last_state)
        callback.on_rollout_start()
        step_all = self._collect_async if self.async_rollout else self._collect_sync
        if not step_all(env, callback, rollout_buffer, n_rollout_steps):
            return False
        dones = self._last_episode_starts
        with torch.no_grad():
            last_values = self.policy.value(
                _obs_tensor(self._last_obs, self.device),
                self._last_state,
                torch.as_tensor(dones, dtype=torch.float32, device=self.device),
            )
        rollout_buffer.compute_returns_and_advantage(last_values, dones, self.gamma, self.gae_lambda)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _collect_sync(self, env: VecEnv, callback: BaseCallback, rollout_buffer: SequenceBuffer, n_rollout_steps: int) -> bool:
        """All envs act, then all step, ``n_rollout_steps`` times."""
        for _ in range(n_rollout_steps):
            obs, starts, state = cast(np.ndarray, self._last_obs), cast(np.ndarray, self._last_episode_starts), self._last_state
            assert state is not None
            with torch.no_grad():
                step = self._act(obs, state, starts, self._draw_step(env.num_envs), slice(None))
            acts = step.actions.cpu().numpy()  # the one copy to the host the envs need
            new_obs, rewards, dones, infos = env.step(self._env_actions(acts))
            recorded = self._record_step(
                env, callback, rollout_buffer, step, acts, cast(np.ndarray, new_obs), rewards, dones, infos
            )
            # stopped or not, the envs took the step: a next learn goes on from it (SB3 would keep the step's inputs)
            self._last_obs, self._last_episode_starts, self._last_state = new_obs, dones, step.state
            if not recorded:
                return False
        return True

    def _collect_async(self, env: VecEnv, callback: BaseCallback, rollout_buffer: SequenceBuffer, n_rollout_steps: int) -> bool:
        """Two halves of the envs in turn: while one half steps, the network computes the other's
        actions, and the bookkeeping of a step runs while both halves take the next one."""
        halves = self._async_halves(env)
        assert isinstance(env, GroupSteppingVecEnv)  # checked by _async_halves
        spans = [env.step_groups[h[0]].start for h in halves] + [env.num_envs]
        rows = [slice(spans[k], spans[k + 1]) for k in range(len(halves))]
        n = env.num_envs

        def launch(
            k: int, obs: np.ndarray, starts: np.ndarray, state: RecurrentState, draws: StepDraws
        ) -> tuple[StepOutput, np.ndarray]:
            with torch.no_grad():
                part = self._act(obs[rows[k]], _rows(state, rows[k]), starts[rows[k]], draws, rows[k])
            acts = part.actions.cpu().numpy()  # the one copy to the host the envs need
            env_acts = self._env_actions(acts)
            for g in halves[k]:
                r = env.step_groups[g]
                env.step_async_group(g, env_acts[r.start - rows[k].start : r.stop - rows[k].start])
            return part, acts

        def joined(parts: list[tuple[StepOutput, np.ndarray]]) -> tuple[StepOutput, np.ndarray]:
            return StepOutput.cat([p for p, _ in parts]), np.concatenate([a for _, a in parts])

        def wait(half: list[int], obs: np.ndarray, rewards: np.ndarray, dones: np.ndarray, infos: list[dict]) -> None:
            for g in half:
                r = env.step_groups[g]
                o, rewards[r.start : r.stop], dones[r.start : r.stop], infos[r.start : r.stop] = env.step_wait_group(g)
                obs[r.start : r.stop] = o

        obs, starts, state = cast(np.ndarray, self._last_obs), cast(np.ndarray, self._last_episode_starts), self._last_state
        assert state is not None
        draws = self._draw_step(n)
        step, acts = joined([launch(k, obs, starts, state, draws) for k in range(len(halves))])
        for t in range(n_rollout_steps):
            new_obs, rewards = np.empty_like(obs), np.empty(n, np.float32)
            dones = np.empty(n, bool)
            infos: list[dict] = [{} for _ in range(n)]
            parts = []
            for k, half in enumerate(halves):
                wait(half, new_obs, rewards, dones, infos)  # the half's step t, then at once its step t + 1
                if t + 1 < n_rollout_steps:
                    draws = self._draw_step(n) if k == 0 else draws  # once per step, for all envs, before any half acts
                    parts.append(launch(k, new_obs, dones, step.state, draws))
            if not self._record_step(env, callback, rollout_buffer, step, acts, new_obs, rewards, dones, infos):
                if parts:  # the next step is in flight: let it land so that the envs and _last_obs agree (and count it)
                    for half in halves:
                        wait(half, new_obs, rewards, dones, infos)
                    self.num_timesteps += n
                    self._update_info_buffer(infos, dones)
                    step, acts = joined(parts)
                self._last_obs, self._last_episode_starts, self._last_state = new_obs, dones, step.state
                return False
            self._last_obs, self._last_episode_starts, self._last_state = new_obs, dones, step.state
            obs = new_obs
            if parts:
                step, acts = joined(parts)
        return True

    def train(self) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        buf = self.rollout_buffer
        assert buf.initial_state is not None
        actions = buf.tensor("actions")
        if isinstance(self.action_space, spaces.Discrete):
            actions = actions.long()
        eps = None if buf.noise is None else buf.tensor("noise")
        values, log_probs, entropy, kl = self.policy.evaluate_sequence(
            buf.tensor("obs"), actions, buf.tensor("episode_starts"), buf.initial_state, eps
        )
        loss, parts = self._rollout_loss(buf, values, log_probs, entropy, kl)
        self.policy.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
        self.policy.optimizer.step()
        self._log_update(buf, parts, kl)

    def _rollout_loss(
        self, buf: SequenceBuffer, values: torch.Tensor, log_probs: torch.Tensor, entropy: torch.Tensor,
        kl: torch.Tensor | None, where: str = "",
    ) -> tuple[torch.Tensor, dict[str, float]]:  # fmt: skip
        """The update's loss of the rollout in ``buf`` from the BPTT's values, log-probs,
        entropies and KL ``(T, N)`` (the class docstring's, by ``loss_norm``) and its parts
        (policy, value, entropy: what is logged); FloatingPointError if it is not finite
        (``where`` says which run, in a group)."""
        advantages, returns = buf.tensor("advantages"), buf.tensor("returns")
        if self.loss_norm == "rollout":
            # the paper code's (policy + 5 * value) / T: summed over envs and steps, divided by T
            t_len = float(buf.n_steps)
            policy_loss = -(advantages * log_probs).sum() / t_len
            value_loss = 0.5 * (returns - values).pow(2).sum() / t_len
            entropy_loss = -entropy.sum() / t_len
            loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
            if kl is not None:
                loss = loss + self.policy.kl_coef * kl.sum() / t_len
        else:  # "episode": each piece of an episode divided by its own length
            w = episode_weights(buf.tensor("episode_starts")).to(values.dtype)
            policy_loss = -(w * advantages * log_probs).sum()
            value_loss = 0.5 * (w * (returns - values).pow(2)).sum()
            entropy_loss = -(w * entropy).sum()
            loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
            if kl is not None:
                loss = loss + self.policy.kl_coef * (w * kl).sum()
        parts = {"policy_loss": policy_loss.item(), "value_loss": value_loss.item(), "entropy_loss": entropy_loss.item()}
        if not math.isfinite(loss.item()):  # the whole loss, so that HPA3C's KL term is covered too
            # torch's Categorical checks no logits here (saac's policies build it unchecked): say it before a step spreads it
            raise FloatingPointError(
                f"RecurrentA2C{where}: the loss is not finite at update {self._n_updates + 1} ({parts}); training diverged: "
                "a lower learning_rate or max_grad_norm may help"
            )
        return loss, parts

    def _log_update(self, buf: SequenceBuffer, parts: dict[str, float], kl: torch.Tensor | None) -> None:
        """Counts the update and logs it (its loss ``parts`` per env, comparable across n_envs)."""
        self._n_updates += 1
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/explained_variance", explained_variance(buf.values.flatten(), buf.returns.flatten()))
        per_env = 1.0 / self.n_envs
        for name, value in parts.items():
            self.logger.record(f"train/{name}", value * per_env)
        if kl is not None:
            self.logger.record("train/kl", kl.mean().item())

    def learn(self, total_timesteps: int, callback: Any = None, log_interval: int = 100, tb_log_name: str = "RecurrentA2C",
              reset_num_timesteps: bool = True, progress_bar: bool = False) -> RecurrentA2C:  # fmt: skip
        return super().learn(total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar)


__all__ = ["LOSS_NORMS", "RecurrentA2C", "SequenceBuffer", "episode_weights"]
