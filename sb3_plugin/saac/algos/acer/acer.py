"""``saac.ACER``: actor-critic with experience replay for discrete actions (Wang et al. 2017),
with the paper's SACER and NN-ACER variants (section 4.2). SB3 dropped ACER; this is built on
its ``OnPolicyAlgorithm`` loop (VecEnvs, callbacks, logger, progress bar, save/load)."""

from __future__ import annotations

import pickle
from typing import IO, Any, ClassVar, Unpack

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import update_learning_rate
from stable_baselines3.common.vec_env import VecEnv

from saac import validation
from saac.algos.acer.buffer import SegmentSamples, TrajectoryReplayBuffer
from saac.algos.acer.losses import ACERLoss, acer_loss
from saac.algos.own_policy import LoopSettings, OwnPolicyAlgorithm
from saac.defaults.acer import ACER_DEFAULTS, ACERHyperparams
from saac.policies.acer import ACER_FAMILY, ACERPolicy, ACERState, SegmentOutput
from saac.registry import Variants
from saac.resume import ResumableMixin

REPLAY_NOISE = ("stored", "fresh")
"""What SACER's replayed updates feed the SA layer: the stored activation noise (the exact
importance weight over ``(eps, a)``) or a fresh draw (``rho`` then mixes two draws)."""


class ACER(ResumableMixin, OwnPolicyAlgorithm):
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
    - the gradient projected is that of the whole policy objective, ``g = grad_f [objective +
      ent_coef H(f)]`` (the entropy bonus inside the trust region, as the reference implementations);
    - loss ``-z*.f + q_coef 0.5 (Q_ret - Q(a))^2`` (means over the segment), the gradient clipped
      to ``max_grad_norm``, one optimizer step, then ``theta_a <- alpha theta_a + (1 - alpha) theta``.

    Noise: SACER's behaviour policy is ``mu(a | x, eps)``, the action drawn after the activation
    noise ``eps``; both are stored. Its on-policy update replays the rollout's noise (``rho = 1``
    there, as with ``saac.A2C``). A replayed update, with ``replay_noise="stored"`` (the default),
    replays the stored ``eps`` too: ``rho = pi(a | x, eps) / mu(a | x, eps)`` is the exact
    importance weight over ``(eps, a)`` (the noise has the same law under both policies), 1 while
    the weights have not moved. ``"fresh"`` samples new activations (the paper: "we also use
    stochastic activations for off-policy training") and divides by the stored probabilities of the
    old draw, so ``rho != 1`` even with unchanged weights and Retrace's traces ``min(1, rho)`` are
    cut more than the policy's change warrants. NN-ACER draws one weight-noise sample per update
    (NoisyNet's protocol): the rollout's is kept for its on-policy update, each replayed update
    draws its own (``replay_noise`` concerns SACER's activations). The average network is
    evaluated with the same noise as the trained one.

    Episodes truncated by a time limit are bootstrapped as in SB3 (``r + gamma V(x_final)``),
    but with the value of the network being trained: the buffer keeps the final observation and
    every update, replayed ones included, recomputes ``V(x_final)`` (with an LSTM, one step from
    the state after the cut step), so the target does not go stale. An LSTM is a policy option
    (``policy_kwargs=dict(lstm=True)``): it is zeroed at episode starts inside a segment and a
    replay restarts it from the state stored with the segment.

    One *iteration* is a segment of ``n_steps x n_envs`` env steps, its on-policy update and its
    replayed updates.

    ``save`` leaves the trajectory buffer out (as SB3 leaves its replay buffers);
    ``save_training_state`` / ``load_training_state`` (``saac.resume``) keep it, with the LSTM
    state the next step starts from, the generators (the replay draws' too) and the envs'
    episodes, so that a continued run is the uninterrupted one.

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
    :param q_coef: weight of the Q loss (SB3's loop keeps it as ``vf_coef``, its value-loss weight, too).
    :param ent_coef: weight of the entropy bonus.
    :param max_grad_norm: gradient-norm clip.
    :param replay_noise: SACER's activations in a replayed update: ``"stored"`` (the noise the
        action was chosen with: exact importance weights) or ``"fresh"`` (a new draw).
    :param lr_decay_steps: decay the learning rate linearly to 0 over this many env steps, counted
        from the first step of training and carried over a continued ``learn()`` (the reference
        implementation's ``lrschedule="linear"`` over its budget): an iteration starting after
        ``t`` env steps uses ``learning_rate * max(0, 1 - t / lr_decay_steps)``. None: no decay.
    :param settings: SB3's loop settings as SB3's A2C takes them (``tensorboard_log``,
        ``policy_kwargs``, ``seed``, ``device``, ...) and the live probe's: ``probe`` (with a
        ``tensorboard_log``, log the ``saac/`` scalars: value variance, policy disagreement,
        NoisyNet's |sigma|; ``saac.callbacks``) and ``probe_every`` (iterations, segment +
        updates, between probes; default 100).
    """

    policy_aliases: ClassVar[dict[str, type]] = {c.__name__: c for c in (ACERPolicy, *(v.policy for v in ACER_FAMILY))}
    variants: ClassVar[Variants] = ACER_FAMILY
    DEFAULTS_NOTE: ClassVar[str] = "none: ACER's common settings in the signature (`saac.defaults.ACER_DEFAULTS`)"
    policy_base: ClassVar[type[BasePolicy]] = ACERPolicy
    policy: ACERPolicy  # type: ignore[assignment]  # its own (SB3 types an ActorCriticPolicy)
    rollout_buffer: TrajectoryReplayBuffer  # type: ignore[assignment]  # the replay buffer, which a rollout fills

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
        replay_noise: str = "stored",
        lr_decay_steps: int | None = None,
        _init_setup_model: bool = True,
        **settings: Unpack[LoopSettings],
    ) -> None:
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
        self.replay_noise = validation.choice("replay_noise", replay_noise, REPLAY_NOISE)
        self.lr_decay_steps = validation.optional_integer("lr_decay_steps", lr_decay_steps, low=1)
        self.q_coef = validation.number("q_coef", q_coef, low=0.0)
        validation.number("ent_coef", ent_coef, low=0.0)
        validation.number("max_grad_norm", max_grad_norm, low=0.0, low_open=True)
        if env is not None:
            env = maybe_make_env(env, settings.get("verbose", 0))
            if not isinstance(env.action_space, spaces.Discrete):
                raise ValueError(f"the env's action_space must be gymnasium.spaces.Discrete for ACER, got {env.action_space}")
            if not isinstance(env.observation_space, spaces.Box):
                raise TypeError(
                    f"the env's observation_space must be a gymnasium.spaces.Box for ACER, got {env.observation_space}"
                )
        super().__init__(
            policy, env, learning_rate=learning_rate, n_steps=n_steps, gamma=gamma, gae_lambda=1.0, ent_coef=ent_coef,
            vf_coef=q_coef, max_grad_norm=max_grad_norm, supported_action_spaces=(spaces.Discrete,), **settings,
        )  # fmt: skip
        self._last_state: ACERState | None = None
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
        self._build_policy()
        self._make_buffer()
        # the Poisson replay counts and the replayed segments come from here (seeded by seed; built
        # here, not in __init__, so that a loaded model seeds it with its saved seed)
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

    # --- the training state (saac.resume): the trajectory buffer, the LSTM state, the replay draws
    def _extra_training_state(self) -> dict[str, Any]:
        return {"last_state": None if self._last_state is None else self._last_state.numpy(), "replay_rng": self.replay_rng}

    def _set_extra_training_state(self, state: dict[str, Any]) -> None:
        self.replay_rng = state["replay_rng"]
        if state["last_state"] is not None:
            h, c = (torch.as_tensor(x, device=self.device) for x in state["last_state"])
            self._last_state = ACERState(h, c)

    def _dump_replay_buffer(self, f: IO[bytes]) -> None:
        pickle.dump(self.replay_buffer, f, protocol=pickle.HIGHEST_PROTOCOL)

    def _load_replay_buffer(self, f: IO[bytes]) -> None:
        buf = pickle.load(f)
        if not isinstance(buf, TrajectoryReplayBuffer):
            raise ValueError(f"the training state holds a {type(buf).__name__}, not ACER's TrajectoryReplayBuffer")
        buf.device = self.device
        self.replay_buffer = self.rollout_buffer = buf

    def _before_rollouts(self) -> None:
        if self.replay_buffer.n_envs != self.n_envs:  # a new env of another width: start a new buffer
            self._make_buffer()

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
            # episodes cut by a time limit: their final observation is kept, each update bootstraps from it
            truncated = {
                i: infos[i]["terminal_observation"]
                for i, done in enumerate(dones)
                if done and infos[i].get("terminal_observation") is not None and infos[i].get("TimeLimit.truncated", False)
            }
            rollout_buffer.add(t, self._last_obs, actions, rewards, dones, out.probs, out.eps, truncated)
            self._last_obs, self._last_episode_starts, self._last_state = new_obs, dones, out.state
        rollout_buffer.end_segment(self._last_obs)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    # --- learning -----------------------------------------------------------------------
    def evaluate(self, segment: SegmentSamples, on_policy: bool) -> SegmentOutput:
        """The trained network on ``segment``: with the rollout's activation noise for the
        on-policy update and, with ``replay_noise="stored"``, for a replayed one; fresh
        activations for a replayed one with ``"fresh"``."""
        noise = segment.noise if on_policy or self.replay_noise == "stored" else None
        return self.policy.evaluate_segment(segment.obs, segment.episode_starts, segment.initial_state, noise)

    def bootstrapped_rewards(self, segment: SegmentSamples, out: SegmentOutput) -> torch.Tensor:
        """The segment's rewards ``(T, N)`` with ``gamma V(x_final)`` added where a time limit cut
        the episode, ``V`` that of the network being trained (``out``: it on the segment; with an
        LSTM, one step on from its state after the cut step), constant in the loss."""
        index = segment.truncated_index
        if index.shape[0] == 0:
            return segment.rewards
        t, env = index[:, 0], index[:, 1]
        with torch.no_grad():
            state = ACERState(out.states.h[t, env], out.states.c[t, env])
            values = self.policy.value(segment.truncated_obs, state, torch.zeros(len(t), device=self.device))
        rewards = segment.rewards.clone()
        rewards[t, env] += self.gamma * values
        return rewards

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
            out.logits, out.q, average, segment.actions, self.bootstrapped_rewards(segment, out), segment.dones,
            segment.behaviour_probs,
            self.gamma, self.c, self.delta, self.q_coef, self.ent_coef,
        )  # fmt: skip
        self.policy.optimizer.zero_grad()
        result.loss.backward()
        torch.nn.utils.clip_grad_norm_(self.policy.net.parameters(), self.max_grad_norm)
        self.policy.optimizer.step()
        self.policy.update_average(self.alpha)
        self._n_updates += 1
        return result

    def _update_learning_rate(self, optimizers: list[torch.optim.Optimizer] | torch.optim.Optimizer) -> None:
        lr = self.lr_schedule(self._current_progress_remaining)
        if self.lr_decay_steps is not None:  # env steps before this iteration's segment, over the decay's length
            done = max(0, self.num_timesteps - self.n_steps * self.n_envs)
            lr *= max(0.0, 1.0 - done / self.lr_decay_steps)
        self.logger.record("train/learning_rate", lr)
        for optimizer in optimizers if isinstance(optimizers, list) else [optimizers]:
            update_learning_rate(optimizer, lr)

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


__all__ = ["ACER", "ACER_DEFAULTS", "REPLAY_NOISE", "ACERHyperparams"]
