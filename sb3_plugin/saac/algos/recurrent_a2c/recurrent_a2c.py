"""``saac.RecurrentA2C``: synchronous batched A2C with an LSTM (paper section 3), the training
algorithm of the A3C-LSTM family, which SB3 and sb3-contrib lack."""

from __future__ import annotations

from typing import Any, ClassVar, cast

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import explained_variance, obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs

from saac import validation
from saac.noise_replay import NoiseStore
from saac.paper import PAPER_A3C
from saac.policies.recurrent import POLICY_ALIASES, RecurrentState, RecurrentStochasticPolicy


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


class RecurrentA2C(OnPolicyAlgorithm):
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
    Other arguments as SB3's A2C.
    """

    policy_aliases: ClassVar[dict[str, type]] = dict(POLICY_ALIASES)
    # OnPolicyAlgorithm types these as ActorCriticPolicy and RolloutBuffer; this family brings its own
    policy: RecurrentStochasticPolicy  # type: ignore[assignment]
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
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: torch.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        validation.policy_class(policy, self.policy_aliases, RecurrentStochasticPolicy)
        if clip_reward is not None:
            clip_reward = validation.number("clip_reward", clip_reward, low=0.0, low_open=True)
        validation.integer("n_steps", n_steps, low=1)
        super().__init__(
            policy, env, learning_rate=learning_rate, n_steps=n_steps, gamma=gamma, gae_lambda=gae_lambda,  # type: ignore[arg-type]  # see policy above
            ent_coef=ent_coef, vf_coef=vf_coef, max_grad_norm=max_grad_norm, use_sde=False, sde_sample_freq=-1,
            stats_window_size=stats_window_size, tensorboard_log=tensorboard_log, policy_kwargs=policy_kwargs,
            verbose=verbose, seed=seed, device=device, _init_setup_model=False,
            supported_action_spaces=(spaces.Discrete, spaces.Box),
        )  # fmt: skip
        self.clip_reward = clip_reward
        self._last_state: RecurrentState | None = None
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        kwargs = dict(self.policy_kwargs)
        self.policy = self.policy_class(self.observation_space, self.action_space, self.lr_schedule, **kwargs)  # type: ignore[assignment]  # checked next
        if not isinstance(self.policy, RecurrentStochasticPolicy):
            raise ValueError(f"policy must be a RecurrentStochasticPolicy (or a variant name), got {type(self.policy).__name__}")
        self.policy = self.policy.to(self.device)
        action_shape = () if isinstance(self.action_space, spaces.Discrete) else self.action_space.shape
        self.rollout_buffer = SequenceBuffer(self.n_steps, self.n_envs, self.observation_space.shape, action_shape, self.device)  # type: ignore[arg-type]  # gymnasium types shape as optional
        self._last_state = self.policy.initial_state(self.n_envs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_last_state"]

    def _setup_learn(self, *args: Any, **kwargs: Any) -> Any:
        out = super()._setup_learn(*args, **kwargs)
        if self._last_state is None or self._last_state.h.shape[0] != self.n_envs or kwargs.get("reset_num_timesteps", True):
            self._last_state = self.policy.initial_state(self.n_envs)
        return out

    def collect_rollouts(self, env: VecEnv, callback: BaseCallback, rollout_buffer: SequenceBuffer, n_rollout_steps: int) -> bool:  # type: ignore[override]
        assert self._last_obs is not None and self._last_state is not None
        self.policy.set_training_mode(False)
        rollout_buffer.reset(self._last_state)
        callback.on_rollout_start()
        dones = np.zeros(env.num_envs, dtype=bool)
        for _ in range(n_rollout_steps):
            with torch.no_grad():
                obs_t = _obs_tensor(self._last_obs, self.device)
                starts = torch.as_tensor(self._last_episode_starts, dtype=torch.float32, device=self.device)
                actions, values, log_probs, state, eps = self.policy.act(obs_t, self._last_state, starts)
            acts = actions.cpu().numpy()
            env_actions = acts
            if isinstance(self.action_space, spaces.Box):
                env_actions = np.clip(acts, self.action_space.low, self.action_space.high)
            new_obs, rewards, dones, infos = env.step(env_actions)
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            rewards = rewards.astype(np.float32)
            if self.clip_reward is not None:  # the env's reward only: a truncation's bootstrap below stays whole
                rewards = np.clip(rewards, -self.clip_reward, self.clip_reward)
            for i, done in enumerate(dones):
                # bootstrap truncated episodes with the value of their last observation
                if done and infos[i].get("terminal_observation") is not None and infos[i].get("TimeLimit.truncated", False):
                    term = cast(torch.Tensor, self.policy.obs_to_tensor(infos[i]["terminal_observation"])[0])
                    one = RecurrentState(state.h[i : i + 1], state.c[i : i + 1], state.z[i : i + 1])
                    with torch.no_grad():
                        rewards[i] += self.gamma * float(self.policy.value(term, one, torch.zeros(1, device=self.device))[0])
            # as SB3's collect_rollouts: _setup_learn has set both, and the observations are one array
            rollout_buffer.add(self._last_obs, acts, rewards, self._last_episode_starts, values, log_probs, eps)  # type: ignore[arg-type]
            self._last_obs, self._last_episode_starts, self._last_state = new_obs, dones, state  # type: ignore[assignment]
        with torch.no_grad():
            last_values = self.policy.value(
                _obs_tensor(new_obs, self.device),
                self._last_state,
                torch.as_tensor(dones, dtype=torch.float32, device=self.device),
            )
        rollout_buffer.compute_returns_and_advantage(last_values, dones, self.gamma, self.gae_lambda)
        callback.update_locals(locals())
        callback.on_rollout_end()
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
        advantages, returns = buf.tensor("advantages"), buf.tensor("returns")
        # the paper code's (policy + 5 * value) / T: summed over envs and steps, divided by T
        t_len = float(buf.n_steps)
        policy_loss = -(advantages * log_probs).sum() / t_len
        value_loss = 0.5 * (returns - values).pow(2).sum() / t_len
        entropy_loss = -entropy.sum() / t_len
        loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
        if kl is not None:
            loss = loss + self.policy.kl_coef * kl.sum() / t_len
        self.policy.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
        self.policy.optimizer.step()
        self._n_updates += 1
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/explained_variance", explained_variance(buf.values.flatten(), buf.returns.flatten()))
        per_env = 1.0 / self.n_envs  # logged per env, comparable across n_envs
        self.logger.record("train/entropy_loss", entropy_loss.item() * per_env)
        self.logger.record("train/policy_loss", policy_loss.item() * per_env)
        self.logger.record("train/value_loss", value_loss.item() * per_env)
        if kl is not None:
            self.logger.record("train/kl", kl.mean().item())

    def learn(self, total_timesteps: int, callback: Any = None, log_interval: int = 100, tb_log_name: str = "RecurrentA2C",
              reset_num_timesteps: bool = True, progress_bar: bool = False) -> RecurrentA2C:  # fmt: skip
        return super().learn(total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar)


__all__ = ["RecurrentA2C", "SequenceBuffer"]
