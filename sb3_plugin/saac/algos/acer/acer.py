"""``saac.ACER``: actor-critic with experience replay for discrete actions (Wang et al. 2017),
with the paper's SACER and NN-ACER variants (section 4.2). SB3 dropped ACER; this is built on
its ``OnPolicyAlgorithm`` loop (VecEnvs, callbacks, logger, progress bar, save/load)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.vec_env import VecEnv

from saac import validation
from saac.algos.acer.buffer import SegmentSamples, TrajectoryReplayBuffer
from saac.algos.acer.losses import ACERLoss, acer_loss
from saac.callbacks import LiveProbeMixin
from saac.policies.acer import ACER_POLICY_ALIASES, ACER_VARIANTS, ACERPolicy, ACERState, SegmentOutput


@dataclass(frozen=True)
class ACERHyperparams:
    """ACER's common defaults (Wang et al. 2017 and its public reimplementations), ``saac.ACER``'s
    signature: segments of ``n_steps``; ``replay_ratio`` replayed updates per on-policy one
    (Poisson); replay from ``replay_start`` stored transitions; truncation ``c``; trust region
    ``delta`` against the average network, ``theta_a <- alpha theta_a + (1 - alpha) theta``;
    loss ``policy + q_coef Q - ent_coef H``; RMSprop (the policy's) with ``learning_rate``,
    gradient norm clipped to ``max_grad_norm``."""

    learning_rate: float = 7e-4
    n_steps: int = 20
    gamma: float = 0.99
    replay_ratio: float = 4.0
    replay_start: int = 1_000
    buffer_size: int = 50_000
    c: float = 10.0
    delta: float = 1.0
    alpha: float = 0.99
    q_coef: float = 0.5
    ent_coef: float = 0.01
    max_grad_norm: float = 10.0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


ACER_DEFAULTS = ACERHyperparams()
"""The defaults of ``saac.ACER``."""


class ACER(LiveProbeMixin, OnPolicyAlgorithm):
    """Actor-critic with experience replay (Wang et al. 2017), discrete actions, with the paper's
    variants (section 4.2): ``"ACER"``, ``"SACER"`` (the SA layer ``z = mu + sigma * eps``) and
    ``"NN-ACER"`` (NoisyNet policy and Q heads).

    Each iteration collects a segment of ``n_steps`` x ``n_envs`` into a trajectory replay buffer
    (with the behaviour probabilities ``mu(.|x)``, SACER's activation noise and the LSTM state at
    the segment's start), makes one on-policy update on it, then ``K ~ Poisson(replay_ratio)``
    updates on segments drawn uniformly from the buffer once it holds ``replay_start``
    transitions. An update, with ``f = pi(.|x)``, ``rho = f / mu``, ``V = sum_a f(a) Q(a)``:

    - Retrace targets, backwards from ``Q_ret = V(x_T)``: ``Q_ret <- r_t + gamma Q_ret`` (cut at
      terminals), the target of ``Q(x_t, a_t)``, then ``Q_ret <- min(1, rho_t)(Q_ret - Q(x_t, a_t)) + V(x_t)``;
    - the truncated importance-sampling gradient with bias correction,
      ``g = min(c, rho_t) grad log f(a_t) (Q_ret - V) + sum_a [1 - c / rho(a)]_+ f(a) grad log f(a) (Q(a) - V)``;
    - the efficient trust region in ``f``: ``k = grad_f KL(f_avg || f)``,
      ``z* = g - max(0, (k.g - delta) / |k|^2) k``, backpropagated from ``f`` into the network;
    - loss ``-z*.f - ent_coef H(f) + q_coef 0.5 (Q_ret - Q(a))^2`` (means over the segment), the
      gradient clipped to ``max_grad_norm``, one optimizer step, then
      ``theta_a <- alpha theta_a + (1 - alpha) theta``.

    Noise: SACER's on-policy update replays the noise the rollout acted with (so ``rho = 1``
    there, as with ``saac.A2C``); a replayed update samples fresh activations (the paper: "we
    also use stochastic activations for off-policy training") and ``rho`` divides by the stored
    probabilities of the sampled activation the action came from. NN-ACER draws one noise sample
    per update: the rollout's is kept for its on-policy update, each replayed update draws its
    own. The average network is evaluated with the same noise as the trained one.

    Episodes truncated by a time limit are bootstrapped as in SB3 (``r + gamma V(x_final)`` with
    the behaviour network's value, stored in the buffer). An LSTM is a policy option
    (``policy_kwargs=dict(lstm=True)``): it is zeroed at episode starts inside a segment and a
    replay restarts it from the state stored with the segment.

    :param policy: ``"ACER"``, ``"SACER"``, ``"NN-ACER"`` or an ``ACERPolicy`` subclass.
    :param env: the environment (a VecEnv, a Gymnasium env or its id); Discrete actions.
    :param learning_rate: RMSprop's learning rate (or a schedule of the remaining progress).
    :param n_steps: segment length per env (updates happen every ``n_steps``).
    :param gamma: discount factor.
    :param replay_ratio: mean number of replayed updates per on-policy update (Poisson; 0: on-policy only).
    :param replay_start: stored transitions before replay starts.
    :param buffer_size: transitions the replay buffer holds (whole segments of ``n_steps * n_envs``;
        observations are kept in their space's dtype: a 3x80x80 float32 frame takes 77 kB).
    :param c: importance-weight truncation.
    :param delta: trust-region bound on the linearised KL to the average policy.
    :param alpha: decay of the average network.
    :param trust_region: use the trust region (False: ``z* = g``).
    :param q_coef: weight of the Q loss.
    :param ent_coef: weight of the entropy bonus.
    :param max_grad_norm: gradient-norm clip.
    :param probe: with a ``tensorboard_log``, log the ``saac/`` scalars (value variance, policy
        disagreement, NoisyNet's |sigma|; ``saac.callbacks``) on a fixed probe batch.
    :param probe_every: iterations (segment + updates) between probes (default 100).
    Other arguments as SB3's A2C.
    """

    VARIANTS: ClassVar[tuple[str, ...]] = ACER_VARIANTS
    policy_aliases: ClassVar[dict[str, type]] = dict(ACER_POLICY_ALIASES)
    # OnPolicyAlgorithm types these as ActorCriticPolicy and RolloutBuffer; ACER brings its own
    policy: ACERPolicy  # type: ignore[assignment]
    rollout_buffer: TrajectoryReplayBuffer  # type: ignore[assignment]

    def __init__(
        self,
        policy: str | type[ACERPolicy],
        env: GymEnv | str | None,
        learning_rate: float | Schedule = ACER_DEFAULTS.learning_rate,
        n_steps: int = ACER_DEFAULTS.n_steps,
        gamma: float = ACER_DEFAULTS.gamma,
        replay_ratio: float = ACER_DEFAULTS.replay_ratio,
        replay_start: int = ACER_DEFAULTS.replay_start,
        buffer_size: int = ACER_DEFAULTS.buffer_size,
        c: float = ACER_DEFAULTS.c,
        delta: float = ACER_DEFAULTS.delta,
        alpha: float = ACER_DEFAULTS.alpha,
        trust_region: bool = True,
        q_coef: float = ACER_DEFAULTS.q_coef,
        ent_coef: float = ACER_DEFAULTS.ent_coef,
        max_grad_norm: float = ACER_DEFAULTS.max_grad_norm,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: torch.device | str = "auto",
        probe: bool = True,
        probe_every: int | None = None,
        _init_setup_model: bool = True,
    ) -> None:
        validation.policy_class(policy, self.policy_aliases, ACERPolicy)
        validation.integer("n_steps", n_steps, low=1)
        validation.probability("gamma", gamma)
        self.replay_ratio = validation.number("replay_ratio", replay_ratio, low=0.0)
        self.replay_start = validation.integer("replay_start", replay_start, low=0)
        self.buffer_size = validation.integer("buffer_size", buffer_size, low=1)
        self.c = validation.number("c", c, low=0.0, low_open=True)
        self.delta = validation.number("delta", delta, low=0.0, low_open=True)
        self.alpha = validation.number("alpha", alpha, low=0.0)
        if not self.alpha < 1.0:
            raise ValueError(f"alpha (the average network's decay) must be in [0, 1), got {alpha!r}")
        self.trust_region = validation.boolean("trust_region", trust_region)
        self.q_coef = validation.number("q_coef", q_coef, low=0.0)
        validation.number("ent_coef", ent_coef, low=0.0)
        validation.number("max_grad_norm", max_grad_norm, low=0.0, low_open=True)
        if policy_kwargs is not None and not isinstance(policy_kwargs, dict):
            raise TypeError(f"policy_kwargs must be a dict or None, got {type(policy_kwargs).__name__}")
        if env is not None:
            env = maybe_make_env(env, verbose)
            if not isinstance(env.action_space, spaces.Discrete):
                raise ValueError(f"the env's action_space must be gymnasium.spaces.Discrete for ACER, got {env.action_space}")
            if not isinstance(env.observation_space, spaces.Box):
                raise TypeError(
                    f"the env's observation_space must be a gymnasium.spaces.Box for ACER, got {env.observation_space}"
                )
        super().__init__(
            policy, env, learning_rate=learning_rate, n_steps=n_steps, gamma=gamma, gae_lambda=1.0,
            ent_coef=ent_coef, vf_coef=q_coef, max_grad_norm=max_grad_norm, use_sde=False, sde_sample_freq=-1,
            stats_window_size=stats_window_size, tensorboard_log=tensorboard_log, policy_kwargs=policy_kwargs,
            verbose=verbose, seed=seed, device=device, _init_setup_model=False, supported_action_spaces=(spaces.Discrete,),
            probe=probe, probe_every=probe_every,
        )  # fmt: skip
        self._last_state: ACERState | None = None
        # the Poisson replay counts and the replayed segments come from here (seeded by seed)
        self.replay_rng = np.random.default_rng(seed)
        if _init_setup_model:
            self._setup_model()

    # --- construction -------------------------------------------------------------------
    def _setup_model(self) -> None:
        segment = self.n_steps * self.n_envs
        if self.buffer_size < segment:
            raise ValueError(
                f"buffer_size must hold at least one segment, n_steps * n_envs = {self.n_steps} * {self.n_envs} = {segment}, "
                f"got {self.buffer_size}"
            )
        capacity = self.buffer_size // segment * segment
        if self.replay_ratio > 0 and self.replay_start > capacity:
            raise ValueError(
                f"replay_start must be <= the buffer's capacity ({capacity} transitions in whole segments) "
                f"or replay never starts, got {self.replay_start}"
            )
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.policy = self.policy_class(self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs)  # type: ignore[assignment]  # checked next
        if not isinstance(self.policy, ACERPolicy):
            raise TypeError(f"policy must be an ACERPolicy (or a variant name), got {type(self.policy).__name__}")
        self.policy = self.policy.to(self.device)
        self._make_buffer()
        self.replay_rng = np.random.default_rng(self.seed)

    def _make_buffer(self) -> None:
        segment = self.n_steps * self.n_envs
        self.replay_buffer = TrajectoryReplayBuffer(
            self.buffer_size // segment, self.n_steps, self.n_envs, self.observation_space.shape,  # type: ignore[arg-type]  # a Box's shape
            self.observation_space.dtype, self.policy.n_actions,  # type: ignore[arg-type]  # a Box's dtype
            self.policy.lstm_hidden_size if self.policy.lstm else 0, self.device,
        )  # fmt: skip
        self.rollout_buffer = self.replay_buffer  # OnPolicyAlgorithm.learn hands it to collect_rollouts
        self._last_state = self.policy.initial_state(self.n_envs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_last_state", "replay_rng"]

    def _setup_learn(
        self, total_timesteps: int, callback: Any = None, reset_num_timesteps: bool = True, tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:  # fmt: skip
        out = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        if self.replay_buffer.n_envs != self.n_envs:  # a new env of another width: start a new buffer
            self._make_buffer()
        # the env is reset with the counter: the LSTM state restarts with it, and carries on otherwise
        if self._last_state is None or reset_num_timesteps or self._last_state.h.shape[0] != self.n_envs:
            self._last_state = self.policy.initial_state(self.n_envs)
        return out

    # --- acting -------------------------------------------------------------------------
    def collect_rollouts(  # type: ignore[override]
        self, env: VecEnv, callback: BaseCallback, rollout_buffer: TrajectoryReplayBuffer, n_rollout_steps: int
    ) -> bool:
        assert self._last_obs is not None and self._last_state is not None
        # leaving training mode draws NN-ACER's noise for this rollout and its on-policy update
        self.policy.set_training_mode(False)
        rollout_buffer.begin_segment(self._last_state, np.asarray(self._last_episode_starts))
        callback.on_rollout_start()
        for t in range(n_rollout_steps):
            with torch.no_grad():
                obs_t = torch.as_tensor(self._last_obs, device=self.device)
                starts = torch.as_tensor(self._last_episode_starts, dtype=torch.float32, device=self.device)
                out = self.policy.act(obs_t, self._last_state, starts)
            actions = out.actions.cpu().numpy()
            new_obs, rewards, dones, infos = env.step(actions)
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            rewards = rewards.astype(np.float32)
            for i, done in enumerate(dones):
                # bootstrap episodes cut by a time limit with the value of their last observation (as SB3)
                if done and infos[i].get("terminal_observation") is not None and infos[i].get("TimeLimit.truncated", False):
                    term = torch.as_tensor(infos[i]["terminal_observation"], device=self.device).unsqueeze(0)
                    one = ACERState(out.state.h[i : i + 1], out.state.c[i : i + 1])
                    with torch.no_grad():
                        rewards[i] += self.gamma * float(self.policy.value(term, one, torch.zeros(1, device=self.device))[0])
            rollout_buffer.add(t, self._last_obs, actions, rewards, dones, out.probs, out.eps)  # type: ignore[arg-type]  # one array of observations
            self._last_obs, self._last_episode_starts, self._last_state = new_obs, dones, out.state  # type: ignore[assignment]
        rollout_buffer.end_segment(self._last_obs)  # type: ignore[arg-type]
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    # --- learning -----------------------------------------------------------------------
    def evaluate(self, segment: SegmentSamples, on_policy: bool) -> SegmentOutput:
        """The trained network on ``segment``: with the rollout's activation noise for the
        on-policy update, fresh activations for a replayed one."""
        noise = segment.noise if on_policy else None
        return self.policy.evaluate_segment(segment.obs, segment.episode_starts, segment.initial_state, noise)

    def update(self, segment: SegmentSamples, on_policy: bool) -> ACERLoss:
        """One gradient step of ACER on ``segment``, then the average network's update."""
        if not on_policy:
            self.policy.reset_noise()  # NN-ACER: a noise sample per update
        out = self.evaluate(segment, on_policy)
        average = None
        if self.trust_region:
            with torch.no_grad():
                avg = self.policy.evaluate_segment(segment.obs, segment.episode_starts, segment.initial_state, out.eps, True)
            average = avg.logits[:-1]
        result = acer_loss(
            out.logits, out.q, average, segment.actions, segment.rewards, segment.dones, segment.behaviour_probs,
            self.gamma, self.c, self.delta, self.q_coef, self.ent_coef,
        )  # fmt: skip
        self.policy.optimizer.zero_grad()
        result.loss.backward()
        torch.nn.utils.clip_grad_norm_(self.policy.net.parameters(), self.max_grad_norm)
        self.policy.optimizer.step()
        self.policy.update_average(self.alpha)
        self._n_updates += 1
        return result

    def train(self) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        buf = self.replay_buffer
        on = self.update(buf.latest(), on_policy=True)
        n_replays = 0
        if self.replay_ratio > 0 and buf.n_transitions >= self.replay_start:
            n_replays = int(self.replay_rng.poisson(self.replay_ratio))
        replays = [self.update(buf.sample(self.replay_rng), on_policy=False) for _ in range(n_replays)]
        log = self.logger.record
        log("train/n_updates", self._n_updates, exclude="tensorboard")
        log("train/n_replays", n_replays)
        log("train/buffer_transitions", buf.n_transitions)
        for name in ("policy_loss", "q_loss", "entropy", "rho", "trust_region_active"):
            log(f"train/{name}", getattr(on, name))
            if replays:
                log(f"train/replay_{name}", float(np.mean([getattr(r, name) for r in replays])))

    def learn(self, total_timesteps: int, callback: Any = None, log_interval: int = 100, tb_log_name: str = "ACER",
              reset_num_timesteps: bool = True, progress_bar: bool = False) -> ACER:  # fmt: skip
        return super().learn(total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar)


__all__ = ["ACER", "ACER_DEFAULTS", "ACERHyperparams"]
