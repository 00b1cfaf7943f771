"""The training-time schedule of parameter-space noise (Plappert et al.; SB2's DDPG semantics),
for SB3's TD3-family algorithms; the noise itself lives in ``saac.policies.ddpg.ParamNoisePolicy``."""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import MaybeCallback

from saac.policies.ddpg import ParamNoisePolicy


class ParamNoiseMixin:
    """For SB3 off-policy algorithms (before the SB3 class in the bases); inert unless the policy
    is a :class:`ParamNoisePolicy`.

    - The acting copy is re-perturbed whenever an episode ends, and when ``learn`` starts on a
      freshly reset env. With several envs one perturbed copy acts for all of them and is
      re-perturbed whenever any env's episode ends: one forward per step whatever ``n_envs``, and
      exactly SB2's schedule for one env; the price is that with envs of unequal episode lengths
      a perturbation can change inside another env's episode.
    - Every ``policy.adapt_every`` gradient steps sigma adapts on a replay batch (SB2 adapts at
      the first of every 50 train steps). The check runs after SB3's ``train()``, once per
      multiple of ``adapt_every`` the update counter crossed, so no training loop is copied.
    - ``train/param_noise_std`` (sigma) and ``train/param_noise_distance`` (the last measured
      distance) are logged.
    """

    policy: Any
    logger: Any
    replay_buffer: ReplayBuffer | None
    _n_updates: int
    _last_obs: Any
    _vec_normalize_env: Any

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> Any:
        fresh = reset_num_timesteps or self._last_obs is None  # SB3 resets the env exactly then
        out = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)  # type: ignore[misc]
        if fresh and isinstance(self.policy, ParamNoisePolicy):
            self.policy.perturb_behaviour_actor()
        return out

    def _store_transition(self, replay_buffer: ReplayBuffer, buffer_action: np.ndarray, new_obs: Any,
                          reward: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]) -> None:  # fmt: skip
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)  # type: ignore[misc]
        if isinstance(self.policy, ParamNoisePolicy) and np.any(dones):
            self.policy.perturb_behaviour_actor()

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        before = self._n_updates
        super().train(gradient_steps, batch_size)  # type: ignore[misc]
        if not isinstance(self.policy, ParamNoisePolicy) or self.replay_buffer is None:
            return
        every = self.policy.adapt_every
        for _ in range(self._n_updates // every - before // every):
            obs = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env).observations
            self.policy.adapt_param_noise(obs)
        self.logger.record("train/param_noise_std", self.policy.param_noise_std)
        if self.policy.last_distance is not None:
            self.logger.record("train/param_noise_distance", self.policy.last_distance)


__all__ = ["ParamNoiseMixin"]
