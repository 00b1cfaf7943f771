"""The protocol's configuration: one schema with defaults, presets, and the checks that run
before any training starts."""

from __future__ import annotations

import dataclasses
import importlib
import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
from gymnasium import spaces

from saac import validation
from saac.bench.models import MODELS, ModelSpec, model_spec, variant_of
from saac.defaults import DDPG_DEFAULTS, DQN_DEFAULTS, LILLICRAP_DDPG, MINATAR_DQN, PAPER_A3C
from saac.eval.episodes import parse_scheme
from saac.policies.minatar import MinAtarConvTrunk, MinAtarTrunk
from saac.policies.trunks import PaperConvTrunk


@dataclass
class ProtocolConfig:
    """What ``saac.bench run`` trains and how it validates and tests (paper section 5.2).

    The defaults (``PRESETS["short"]``) are a short protocol on a memory task with the MLP trunk;
    ``"demo"`` is the same with 2 runs per model; ``"paper"`` holds the paper's Atari settings
    (64 envs x 20 steps, 150k updates, LSTM 512); ``"ddpg"`` the DDPG family on BipedalWalker
    (Table 4's left half); ``"minatar"`` the A3C family on three MinAtar games with MinAtar's trunk;
    ``"minatar-study"`` the A3C family on MinAtar at the paper's s = 4; ``"ddpg-explore"`` the DDPG
    family (with TD3 and SA-TD3) on MountainCarContinuous and LunarLanderContinuous, each env with
    its own budget and solve threshold; ``"acer"`` Table 4's right half on CarRacing;
    ``"acer-minatar"`` the ACER family on MinAtar (``"acer-minatar-t5"``: with the A3C study's
    t_max 5); ``"dqn"`` the DQN family on MinAtar. Each setting's source:
    ``python -m saac.bench presets <name>``.

    One *iteration* ("update" in the files) is ``n_envs x n_steps`` env steps: for the on-policy
    models one rollout and its update; for the off-policy models the env steps collected between
    two training phases (each of ``gradient_steps`` gradient steps).
    """

    models: list[str] = field(default_factory=lambda: ["A3C-LSTM", "SA3C", "NN-A3C"])
    """model names (see saac.bench.MODELS)."""
    envs: list[str] = field(default_factory=lambda: ["saac/CueRecall-v0"])
    """Gymnasium ids ('pkg:ns/Env-v0' imports pkg first)."""
    env_kwargs: dict[str, Any] = field(default_factory=lambda: {"n_cues": 6, "delay": 3})
    """keyword arguments for gymnasium.make of every env (JSON)."""
    runs: int = 3
    """independent training runs per model and env (protocol step 1, as the paper)."""
    frames: int = 500_000
    """training budget per run, in env steps (agent frames); rounded up to whole updates."""
    updates: int | None = None
    """training budget in updates of n_envs x n_steps; overrides frames when given."""
    n_envs: int = 16
    """parallel training environments (the paper: 64)."""
    n_steps: int = PAPER_A3C.n_steps
    """rollout length t_max."""
    learning_rate: float = 2e-3
    """Adam learning rate (the paper: 5e-4)."""
    gamma: float = PAPER_A3C.gamma
    """discount."""
    gae_lambda: float = PAPER_A3C.gae_lambda
    """GAE tau."""
    ent_coef: float = PAPER_A3C.ent_coef
    """entropy weight."""
    vf_coef: float = PAPER_A3C.vf_coef
    """value weight of the recurrent models, the paper's (policy + 5 value) / T (feed-forward models keep SB3 A2C's)."""
    max_grad_norm: float = PAPER_A3C.max_grad_norm
    """gradient-norm clip of the recurrent models (feed-forward models keep SB3 A2C's)."""
    clip_reward: float | None = None
    """clip training rewards to [-c, c] (the paper: 1 on Atari); none for off."""
    lstm_hidden_size: int = 64
    """LSTM width of the recurrent models (the paper: 512)."""
    head_dim: int = 64
    """width of cat[x, z] read by the heads (the paper: 1024)."""
    net_arch: list[int] | None = field(default_factory=lambda: [64])
    """MLP trunk widths for vector observations; none for the policy's default."""
    trunk: str | None = None
    """features extractor of every model, one of TRUNKS ('minatar': MinAtar's conv + 128 layer; give no net_arch on top); none for the policy's default."""
    env_trunk: dict[str, str] = field(default_factory=dict)
    """per-env features extractor, {env: one of TRUNKS} (JSON); an env not named takes trunk."""
    neg_log_var: float | None = None
    """-log variance of the activation noise; none for the policy's default (6)."""
    model_policy_kwargs: dict[str, dict[str, Any]] = field(default_factory=dict)
    """per-model policy settings over the common ones, {model: {setting: value}} (JSON), e.g. {"HPA3C": {"crelu": true}}."""
    val_every: int = 10
    """validate every this many updates (protocol step 2; the paper: 100)."""
    val_episodes: int = 32
    """greedy (MAP) episodes per validation, all from the validation seed (the paper: 1)."""
    test_seeds: int = 10
    """test seeds, none of them used in training or validation (protocol step 3)."""
    test_episodes: int = 10
    """episodes per test seed; a seed's score is their mean (the paper: 1)."""
    schemes: list[str] = field(default_factory=lambda: ["map", "sample", "vote5", "vote50"])
    """inference schemes tested on stochastic-activation models (Table 3)."""
    table_scheme: str = "vote5"
    """the scheme of Table 2 for stochastic-activation models (the paper: vote over 5)."""
    env_table_scheme: dict[str, str] = field(default_factory=dict)
    """per-env scheme of Table 2 over table_scheme, {env: scheme} (JSON; the paper: one sample on Freeway)."""
    seed: int = 0
    """base seed: validation uses it, tests the next test_seeds, runs the blocks above."""
    variance_checkpoints: int = 4
    """training checkpoints (evenly spaced, first and last included) probed for Fig. 4."""
    variance_steps: int = 700
    """steps of the probed episode (Fig. 4: the first 700)."""
    variance_samples: int = 5
    """activation samples per step for the value variance and the votes (Fig. 3, 4)."""
    vote_states: int = 4
    """states of the first test episode whose sampled actions Fig. 3 shows, evenly spaced."""
    vote_steps: list[int] | None = None
    """the steps Fig. 3 shows instead (those past the episode's end are dropped); none for vote_states."""
    max_eval_steps: int | None = None
    """cut validation and test episodes after this many steps; none for no cut."""
    solve_at: float | None = None
    """validation mean that counts as solving the env (Table 4: the iteration of solving); none for no Table 4."""
    env_solve_at: dict[str, float] = field(default_factory=dict)
    """per-env solve_at, {env: score} (JSON; e.g. each env's Gymnasium reward_threshold); an env not named takes solve_at."""
    env_frames: dict[str, int] = field(default_factory=dict)
    """per-env training budget in env steps, {env: frames} (JSON), over frames and updates; an env not named takes those."""
    stop_when_solved: bool = False
    """stop a run's training once its validation mean reaches solve_at (then test its best checkpoint)."""
    solve_episodes: int | None = None
    """greedy episodes from the validation seed whose mean must reach solve_at to count as solved: the validation's own when <= val_episodes, else played in full at a validation whose mean reached solve_at; none: val_episodes."""
    buffer_size: int = 1_000_000
    """replay buffer size of the off-policy (DDPG family) models."""
    batch_size: int = 256
    """replay batch of the off-policy models."""
    learning_starts: int = 10_000
    """env steps of uniform random actions before the off-policy models train."""
    tau: float = 0.005
    """target-network soft-update rate of the off-policy models."""
    critic_learning_rate: float | None = None
    """the critic's learning rate of the off-policy models (learning_rate is then the actor's); none: the model's default (learning_rate for SB3's settings)."""
    ddpg_defaults: str = "sb3"
    """saac.DDPG's defaults for what the protocol does not set: 'sb3' or 'lillicrap' (Lillicrap et al.'s critic, final-layer init, critic L2, OU dt 1)."""
    dqn_defaults: str = "sb3"
    """saac.DQN's / saac.QRDQN's defaults for what the protocol does not set: 'sb3' or 'minatar' (MinAtar's DQN: centered RMSprop, target copied every 1000 steps, epsilon 1 -> 0.1 over the 100k steps after learning_starts, no gradient clipping)."""
    gradient_steps: int = -1
    """gradient steps per iteration of the off-policy models (-1: as many as env steps collected)."""
    replay_ratio: float = 4.0
    """replayed updates per on-policy update of the ACER family (a Poisson draw)."""
    replay_noise: str = "stored"
    """SACER's activations in a replayed update: 'stored' (exact importance weights) or 'fresh' (saac.ACER's replay_noise)."""
    lr_schedule: str = "constant"
    """the ACER family's learning rate: 'constant' or 'linear' (decayed to 0 over the training budget)."""

    def trunk_of(self, env_id: str) -> str | None:
        """The features extractor (a TRUNKS name) of ``env_id``'s models; none for the policy's default."""
        return self.env_trunk.get(env_id, self.trunk)

    def table_scheme_of(self, env_id: str) -> str:
        """The scheme of Table 2 for the stochastic-activation models on ``env_id``."""
        return self.env_table_scheme.get(env_id, self.table_scheme)

    def for_env(self, env_id: str) -> ProtocolConfig:
        """This config as ``env_id``'s runs see it: its ``env_frames`` budget (``updates`` then
        follows from it) and its ``env_solve_at`` threshold in place of the common ones."""
        changes: dict[str, Any] = {}
        if env_id in self.env_frames:
            changes.update(frames=self.env_frames[env_id], updates=None)
        if env_id in self.env_solve_at:
            changes.update(solve_at=self.env_solve_at[env_id])
        return dataclasses.replace(self, **changes) if changes else self

    @property
    def total_updates(self) -> int:
        if self.updates is not None:
            return self.updates
        return math.ceil(self.frames / (self.n_envs * self.n_steps))

    @property
    def total_frames(self) -> int:
        return self.total_updates * self.n_envs * self.n_steps

    def identity(self) -> dict[str, Any]:
        """The settings two calls on one results folder must share (the set of models, envs
        and runs may grow)."""
        d = dataclasses.asdict(self)
        for key in ("models", "envs", "runs"):
            d.pop(key)
        return d


MINATAR_IDS = [f"saac/MinAtar-{g}-v0" for g in ("Asterix", "Breakout", "Freeway", "Seaquest", "SpaceInvaders")]
MINATAR_STUDY_ENVS, MINATAR_STUDY_T_MAX, MINATAR_STUDY_LR = 16, 5, 1e-3
"""The ``minatar-study`` batch: 16 native envs x t_max 5 at lr 1e-3, the ``minatar`` preset's; the
batch sweep (docs/results/minatar_batch) found 64 envs learning less per frame and, at 2-2.5x
the frames/s, less per second too."""
MINATAR_STUDY_VAL_EVERY = 100_000 // (MINATAR_STUDY_ENVS * MINATAR_STUDY_T_MAX)
"""Validation every ~100k frames."""

TRUNKS: dict[str, type] = {"paper": PaperConvTrunk, "minatar": MinAtarTrunk, "minatar_conv": MinAtarConvTrunk}
"""Features extractors a config may name (``trunk``)."""

MINATAR_STUDY_FRAMES = 2_000_000
"""Frames per run of the MinAtar studies (issue 20: at least 2M)."""
STUDY_GAMES = ("saac/MinAtar-Breakout-v0", "saac/MinAtar-Asterix-v0")
"""The two MinAtar games the noise sweep and the ACER family run on: those where the A3C-LSTM
check (docs/results/minatar_s4_2m) learned clearly within 2M frames (test 21.1 and 25.0 against
a random policy's 0.29 and 0.41), and the first the A3C study runs."""
ACER_MINATAR_VAL_EVERY = 100_000 // (16 * 20)
"""Validation every ~100k frames (312 iterations of 16 envs x 20 steps), as the A3C study's."""
ACER_MINATAR_T5_VAL_EVERY = ACER_MINATAR_VAL_EVERY * 20 // MINATAR_STUDY_T_MAX
"""``acer-minatar-t5``'s validation: 1248 iterations of 16 envs x 5 steps, the same 99,840 frames
as ``acer-minatar``'s, so that the two studies' curves are read at the same frames."""
_ACER_MINATAR: dict[str, Any] = dict(
    models=["ACER", "SACER", "NN-ACER"],
    envs=list(STUDY_GAMES),
    env_kwargs={},
    runs=5,
    frames=MINATAR_STUDY_FRAMES,
    n_envs=16,
    n_steps=20,
    learning_rate=7e-4,
    lr_schedule="linear",
    gamma=0.99,
    ent_coef=0.01,
    max_grad_norm=10.0,
    buffer_size=50_000,
    learning_starts=10_000,
    replay_ratio=4.0,
    replay_noise="stored",
    net_arch=None,
    head_dim=128,
    trunk="minatar",
    neg_log_var=4.0,
    val_every=ACER_MINATAR_VAL_EVERY,
    val_episodes=8,
    test_episodes=5,
    schemes=["map", "sample", "vote5"],
    table_scheme="vote5",
    variance_checkpoints=0,
    vote_states=0,
)
"""The ``acer-minatar`` preset, which ``acer-minatar-t5`` changes in two settings."""
EXPLORE_FRAMES = {"MountainCarContinuous-v0": 50_000, "LunarLanderContinuous-v3": 150_000}
"""The ``ddpg-explore`` budget per env (env steps per run)."""
EXPLORE_SOLVE_AT = {"MountainCarContinuous-v0": 90.0, "LunarLanderContinuous-v3": 200.0}
"""Each env's Gymnasium ``reward_threshold``: its "solved"."""
EXPLORE_LEARNING_STARTS = 1_000
"""Uniformly random env steps before the ``ddpg-explore`` models train (one MountainCar episode)."""

PRESETS: dict[str, dict[str, Any]] = {
    "short": {},
    "demo": dict(runs=2),
    "paper": dict(
        models=["A3C-LSTM", "SA3C", "FSA3C", "HPA3C", "NN-A3C"], envs=["saac/Seaquest-v0"], env_kwargs={},
        runs=3, updates=PAPER_A3C.updates, n_envs=PAPER_A3C.n_envs, n_steps=PAPER_A3C.n_steps,
        learning_rate=PAPER_A3C.learning_rate, gamma=PAPER_A3C.gamma, gae_lambda=PAPER_A3C.gae_lambda,
        ent_coef=PAPER_A3C.ent_coef, vf_coef=PAPER_A3C.vf_coef, max_grad_norm=PAPER_A3C.max_grad_norm,
        clip_reward=PAPER_A3C.clip_reward, lstm_hidden_size=PAPER_A3C.lstm_hidden_size, head_dim=PAPER_A3C.head_dim,
        net_arch=None, val_every=PAPER_A3C.val_every, val_episodes=1, test_episodes=1,
        neg_log_var=4.0, model_policy_kwargs={"HPA3C": {"crelu": True}}, env_table_scheme={"saac/Freeway-v0": "sample"},
        env_trunk={},
    ),
    "ddpg": dict(
        models=["DDPG", "SDDPG", "PN-DDPG"], envs=["saac/BipedalWalker-v0"], env_kwargs={},
        runs=3, updates=10_000, n_envs=1, n_steps=100, ddpg_defaults="lillicrap", learning_rate=LILLICRAP_DDPG.actor_learning_rate,
        critic_learning_rate=LILLICRAP_DDPG.critic_learning_rate, gamma=LILLICRAP_DDPG.gamma, tau=LILLICRAP_DDPG.tau,
        buffer_size=LILLICRAP_DDPG.buffer_size, batch_size=LILLICRAP_DDPG.batch_size, learning_starts=10_000, gradient_steps=-1,
        net_arch=list(LILLICRAP_DDPG.net_arch), neg_log_var=4.0, val_every=10, val_episodes=1, test_episodes=1, solve_at=300.0,
        solve_episodes=100, schemes=["map", "sample", "vote5"], table_scheme="map", variance_checkpoints=0, vote_states=0,
        model_policy_kwargs={"SDDPG": {"final_layer_init": None}},
    ),
    "ddpg-explore": dict(
        models=["DDPG", "SDDPG", "PN-DDPG", "TD3", "SA-TD3"], envs=list(EXPLORE_FRAMES), env_kwargs={}, runs=5,
        frames=max(EXPLORE_FRAMES.values()), env_frames=dict(EXPLORE_FRAMES), n_envs=1, n_steps=100, ddpg_defaults="lillicrap",
        learning_rate=LILLICRAP_DDPG.actor_learning_rate, critic_learning_rate=LILLICRAP_DDPG.critic_learning_rate,
        gamma=LILLICRAP_DDPG.gamma, tau=LILLICRAP_DDPG.tau, buffer_size=LILLICRAP_DDPG.buffer_size,
        batch_size=LILLICRAP_DDPG.batch_size, learning_starts=EXPLORE_LEARNING_STARTS, gradient_steps=-1, net_arch=[64, 64],
        neg_log_var=4.0, val_every=50, val_episodes=5, test_episodes=2, env_solve_at=dict(EXPLORE_SOLVE_AT),
        solve_episodes=100, schemes=["map", "sample", "vote5"], table_scheme="map", variance_checkpoints=0, vote_states=0,
        model_policy_kwargs={"SDDPG": {"final_layer_init": None}, "SA-TD3": {"final_layer_init": None}},
    ),
    "acer": dict(
        models=["ACER", "SACER", "NN-ACER"], envs=["saac/CarRacing-v0"], env_kwargs={"cut_bar": False}, runs=3, updates=10_000,
        n_envs=16, n_steps=20, learning_rate=7e-4, lr_schedule="linear", gamma=0.99, ent_coef=0.01, max_grad_norm=10.0,
        buffer_size=50_000, learning_starts=10_000, replay_ratio=4.0, replay_noise="stored", net_arch=None, head_dim=512,
        lstm_hidden_size=PAPER_A3C.lstm_hidden_size,
        model_policy_kwargs={m: {"lstm": True, "lstm_hidden_size": PAPER_A3C.lstm_hidden_size} for m in ("ACER", "SACER", "NN-ACER")},
        val_every=100, val_episodes=10, test_episodes=1, solve_at=900.0, solve_episodes=10, stop_when_solved=True,
        schemes=["map", "sample", "vote5"], table_scheme="vote5", variance_checkpoints=0, vote_states=0,
    ),
    "acer-minatar": _ACER_MINATAR,
    "acer-minatar-t5": dict(  # acer-minatar with the A3C study's segments, validated at the same frames
        **{k: v for k, v in _ACER_MINATAR.items() if k not in ("n_steps", "val_every")},
        n_steps=MINATAR_STUDY_T_MAX, val_every=ACER_MINATAR_T5_VAL_EVERY,
    ),
    "dqn": dict(
        models=["DQN", "SA-DQN", "NN-DQN", "Greedy-DQN", "Eps10k-DQN"], envs=["saac/MinAtar-Breakout-v0", "saac/MinAtar-SpaceInvaders-v0"],
        env_kwargs={},
        runs=5, frames=MINATAR_DQN.frames, n_envs=1, n_steps=MINATAR_DQN.train_freq, gradient_steps=MINATAR_DQN.gradient_steps,
        dqn_defaults="minatar", learning_rate=MINATAR_DQN.learning_rate, gamma=MINATAR_DQN.gamma,
        buffer_size=MINATAR_DQN.buffer_size, batch_size=MINATAR_DQN.batch_size, learning_starts=MINATAR_DQN.learning_starts,
        trunk="minatar_conv", net_arch=[MINATAR_DQN.hidden], neg_log_var=4.0, val_every=100_000, val_episodes=8, test_episodes=5,
        schemes=["map", "sample", "vote5"], table_scheme="map",
    ),
    "minatar": dict(
        models=["A3C-LSTM", "SA3C", "NN-A3C"], envs=["saac/MinAtar-Breakout-v0", "saac/MinAtar-Freeway-v0", "saac/MinAtar-SpaceInvaders-v0"],
        env_kwargs={}, runs=3, frames=5_000_000, n_envs=16, n_steps=5, learning_rate=1e-3, gamma=0.99,
        lstm_hidden_size=128, head_dim=128, net_arch=None, trunk="minatar", val_every=1250, val_episodes=8, test_episodes=5,
    ),
    "minatar-study": dict(
        models=["A3C-LSTM", "SA3C", "FSA3C", "HPA3C", "NN-A3C"], envs=MINATAR_IDS, env_kwargs={}, runs=5, frames=2_000_000,
        n_envs=MINATAR_STUDY_ENVS, n_steps=MINATAR_STUDY_T_MAX, learning_rate=MINATAR_STUDY_LR, gamma=0.99,
        lstm_hidden_size=128, head_dim=128, net_arch=None, trunk="minatar", neg_log_var=4.0,
        model_policy_kwargs={"HPA3C": {"crelu": True}}, env_table_scheme={"saac/MinAtar-Freeway-v0": "sample"},
        val_every=MINATAR_STUDY_VAL_EVERY, val_episodes=8, test_episodes=5, schemes=["map", "sample", "vote5"],
    ),
}  # fmt: skip
"""Named starting points; flags given on the command line override them.

The ``ddpg`` preset: Table 4's left half, DDPG, SDDPG and PN-DDPG on ``saac/BipedalWalker-v0``.
The baseline "follows exactly as in [20]": every model has Lillicrap et al.'s settings
(``ddpg_defaults="lillicrap"``, ``saac.paper.LILLICRAP_DDPG``: actor lr 1e-4, critic lr 1e-3,
tau 1e-3, batch 64, [400, 300], the action entering the critic at its second layer, critic L2
1e-2, final layers U(+-3e-3), OU theta 0.15 and sigma 0.2 with our time step 1), so that the
variants differ from it only in how they explore. SDDPG samples with s = 4 (``neg_log_var``, the
paper's A3C runs; its DDPG value is in the appendix we do not have; sweep it with
``--neg-log-var``). PN-DDPG "exactly as in [32]": LayerNorm in actor and critic as Plappert et
al.'s reference code, but DDPG's 400-300 networks rather than its 64-64, as the three models
must share networks for the comparison to be of exploration alone. Solved: BipedalWalker's
criterion, Gymnasium's reward threshold 300 as an average over 100 consecutive episodes (Gym's
leaderboard; the paper's text gives 300+ and no count): 100 greedy episodes from the validation
seed, played when a validation episode reaches 300.
Ours: an iteration of 100 env steps followed by 100 gradient steps (SB2's DDPG cycle), 10k
random steps first, a greedy validation episode every 10 iterations, 10k iterations (1M frames).

The ``ddpg-explore`` preset: the DDPG family where exploration decides and a run fits these
CPUs (issue 20, part 3): DDPG, SDDPG (s = 4), PN-DDPG, TD3 and SA-TD3 on
``MountainCarContinuous-v0`` (a sparse goal: an agent that does not explore learns to stand
still, parameter noise's showcase in Plappert et al. 2018) and ``LunarLanderContinuous-v3``, 5
runs, 50k env steps per run on MountainCar and 150k on LunarLander (``env_frames``), solved at
each env's Gymnasium ``reward_threshold`` (90 and 200, ``env_solve_at``) as the mean of 100
greedy episodes from the validation seed. The ``ddpg`` preset's Lillicrap settings for DDPG
(learning rates, tau, batch, critic L2, final-layer init, OU) and for what the others share;
TD3 and SA-TD3 are SB3's TD3 (Gaussian action noise 0.1 for TD3, twin critics, delayed actor,
target smoothing) on the same learning rates, tau and batch. Ours: [64, 64] networks
(Plappert et al.'s size; Lillicrap's [400, 300] trains 2.4x slower here), 1000 random steps
first, an iteration of 100 env steps and 100 gradient steps, validation every 50 iterations
(5000 env steps) over 5 greedy episodes (up to 1000 steps each: an agent that stands still on
MountainCar plays all 999, so validating more often would cost more inference than training),
10 test seeds x 2 episodes. The SA actors keep torch's final-layer
init, as in the ``ddpg`` preset.

The ``acer-minatar`` preset: the ACER family on MinAtar beside the A3C study (issue 20, part 4):
ACER, SACER (s = 4, stored-noise replay with the exact importance weights) and NN-ACER on the two
games of ``STUDY_GAMES`` at the A3C study's 2M frames, 5 runs, MinAtar's trunk (conv + 128) and a
shared layer of 128 (``cat[x, z]``: the A3C study's head width), feed-forward as Wang et al.'s
Atari networks; ACER's common defaults as the ``acer`` preset (16 envs x 20 steps, RMSprop 7e-4
decayed linearly to 0, replay ratio 4 from 10k stored transitions, a 50k-transition buffer,
entropy 0.01, clip 10); validation every ~100k frames over 8 greedy episodes; schemes and
tests as ``minatar-study``.

The ``acer-minatar-t5`` preset: ``acer-minatar`` with segments of 5 steps (the A3C study's t_max)
instead of ACER's 20, four times the updates per frame (each on-policy update followed by its
Poisson(4) replayed ones), validation at the same frames. At 20 the family barely learned Asterix
in 2M frames (docs/results/acer_minatar_t20: test scores 0.8-3.3 against a random policy's 0.64);
one ACER run at 5 scored 19.8 there, A3C-LSTM's level.

The ``acer`` preset: Table 4's right half, ACER, SACER and NN-ACER on ``saac/CarRacing-v0`` (the
discrete action table) with its indicator bar kept (``cut_bar=False``: the paper's observations
include "a black bar containing other driving information", section 5.1), stopped once the
validation mean of 10 greedy episodes reaches 900. An iteration is one segment of 16 envs x 20
steps, its on-policy update and Poisson(4) replayed ones: 10k iterations are 3.2M frames. Every
model has the A3C-LSTM's LSTMCell of 512 (section 4.2: SACER follows the protocol of A3C-LSTM).
16 envs are Wang et al.'s 16 actor-learner threads (the paper's A3C-LSTM ran 64). ACER's common
defaults (Wang et al. 2017 and its reference implementation: RMSprop 7e-4 decayed linearly to 0,
replay ratio 4, c = 10, delta = 1, replay from 10,000 stored transitions). The reference counts
its 50k buffer and its replay start per env; here both count transitions of all envs, as a 50k
buffer per env of 3x80x80 float frames would take 16 x 50k x 77 kB = 62 GB. SACER replays the
stored activation noise (``replay_noise="stored"``: exact importance weights).

The ``minatar`` preset: the A3C family on three MinAtar games (``saac/MinAtar-<Game>-v0``) with
MinAtar's network as the trunk (``trunk="minatar"``: 16 3x3 filters, a 128 layer; no ``net_arch``
on top), LSTM and head widths 128 to match it, MinAtar's discount 0.99 and its paper's budget of
5M frames. Its learning rate and t_max come from a short sweep
of A3C-LSTM on Breakout (16 envs, ~175k frames, mean return of the last 100 training episodes,
seed 0 / seed 1): lr 2e-3, t_max 5: 5.47 / 0.0 (5.5 at 150k, then collapsed); lr 1e-3, t_max 5:
4.86 / 6.14 (rising steadily); lr 1e-3, t_max 20: 2.40; lr 5e-4, t_max 20: 1.09; lr 2e-3,
t_max 20: collapsed to ~0 four times in 624k frames (peak 8.0). So lr 1e-3, the largest that did
not collapse, and t_max 5, which learns about twice as much per frame as t_max 20 at about the
same training frames/s (benchmarks/minatar_throughput.py). A uniformly random policy scores
(100 episodes, mean +- s.e.) Breakout 0.52 +- 0.09, Freeway 0.31 +- 0.05, SpaceInvaders
4.03 +- 0.31. Validation every 1250 updates is every 100k frames.

The ``dqn`` preset: DQN (epsilon-greedy), SA-DQN (s = 4) and NN-DQN (NoisyNet-DQN) on MinAtar's
Breakout and SpaceInvaders with MinAtar's DQN (``examples/dqn.py``, ``saac.algos.dqn.settings.
MINATAR_DQN``): its network (a 16-filter 3x3 conv, ``trunk="minatar_conv"``, and a 128 layer,
``net_arch=[128]``, which is the SA layer in SA-DQN and a noisy layer in NN-DQN), one env, one
update of a 32-transition minibatch per frame from a 100k replay, 5000 uniformly random frames
first, ``dqn_defaults="minatar"`` for the rest (centered RMSprop lr 2.5e-4, alpha 0.95, momentum
0.95, eps 0.01; the Huber loss; the target copied every 1000 frames; DQN's epsilon 1 -> 0.1 over
the next 100k frames, SA-DQN and NN-DQN with none; no gradient clipping), gamma 0.99 and 5M
frames. The envs are saac's ids: each game's minimal action set (MinAtar's ``-v1``: Breakout 3,
SpaceInvaders 4), while MinAtar's published DQN curves used the full set of 6. An iteration is
one frame: validation every 100k frames; Table 2 tests the greedy MAP policy (mean weights for
NN-DQN), whose values SA-DQN's update learns (``update_activations="map"``). Two exploration
controls share DQN's network and settings: Greedy-DQN acts greedily after the random frames (no
epsilon, no noise; MinAtar's sticky actions still on), Eps10k-DQN anneals epsilon 1 -> 0.01 over
the 10k frames after them. Every validation and the test record how often the behaviour action
differs from the greedy one (``greedy_disagreement``)."""


_PAPER_CODE = "paper code (its public A3C-LSTM code)"
_OURS = "ours (the paper is silent)"

_ACER_MINATAR_SOURCES: dict[str, str] = {
    "models": "issue 20, part 4 (the paper's ACER family: ACER, SACER, NoisyNet-ACER)",
    "envs": "issue 20, part 4 (two MinAtar games: STUDY_GAMES, where A3C-LSTM learned within 2M frames)",
    "runs": "issue 20 (5 runs, for power)",
    "frames": "issue 20, part 4 (the A3C study's frames)",
    **dict.fromkeys(
        ["learning_rate", "n_steps", "gamma", "ent_coef", "max_grad_norm", "replay_ratio", "n_envs"],
        "ACER's common defaults (Wang et al. 2017; the acer preset's)",
    ),
    "lr_schedule": "reference code (OpenAI baselines' ACER: lrschedule='linear', to 0 over the budget)",
    "trunk": "MinAtar's network (Young & Tian 2019: 16 3x3 filters, a 128 layer), as the A3C study",
    "head_dim": "ours (the A3C study's head width 128)",
    "neg_log_var": "paper code (s = 4 in its published runs)",
    "replay_noise": "ours (the stored activation noise: exact importance weights, issue 19)",
}

SOURCES: dict[str, dict[str, str]] = {
    "paper": {
        "models": "paper text (section 5: A3C-LSTM, SA3C, FSA3C, HPA3C, NoisyNet-A3C)",
        "envs": "ours (one of Table 2's games; give the others with --envs)",
        "env_kwargs": "paper text (section 5.1: frame skip 2-4, cropped, 80x80: saac/<Game>-v0's defaults)",
        "runs": "paper text (section 5.2, step 1: 3 runs)",
        **dict.fromkeys(
            [
                "updates",
                "n_envs",
                "n_steps",
                "learning_rate",
                "gamma",
                "gae_lambda",
                "ent_coef",
                "vf_coef",
                "max_grad_norm",
                "clip_reward",
                "lstm_hidden_size",
                "head_dim",
                "val_every",
            ],
            _PAPER_CODE,
        ),
        "net_arch": "paper code (the conv trunk feeds the LSTM directly)",
        "val_episodes": "paper code (one greedy validation episode)",
        "test_episodes": "paper text (section 5.2, step 3: one score per test seed)",
        "test_seeds": "paper text (section 5.2, step 3: 10 other seeds)",
        "seed": _OURS,
        "schemes": "paper text (Table 3: MAP, one sample, votes over 5 and 50)",
        "table_scheme": "paper text (Table 2: vote over 5 sampled activations)",
        "env_table_scheme": "paper text (Table 2, footnote 2: 1 sample for Freeway)",
        "neg_log_var": "paper code (s = 4 in its published runs; the layer default stays 6): SA3C, FSA3C and HPA3C's prior",
        "model_policy_kwargs": "paper text (section 5.2: HPA3C with concatenated ReLU)",
        "env_trunk": "paper text names a slimmer CNN for Boxing, Breakout and Freeway whose sizes are in an appendix we "
        "do not have: the paper trunk on every game",
        "trunk": "paper code (the paper's conv trunk for 3x80x80 frames, the policies' default)",
        "variance_steps": "paper text (Fig. 4: the first 700 steps)",
        "variance_samples": "paper text (Fig. 3-4: 5 samples)",
    },
    "ddpg": {
        "models": "paper text (section 5.3: DDPG, SDDPG, parameter-noise DDPG)",
        "envs": "paper text (Table 4: BipedalWalker)",
        "runs": "paper text (Fig. 2: 3 runs)",
        "net_arch": "cited paper (Lillicrap et al. 2016: 400, 300), PN-DDPG too (Plappert et al.'s 64-64 not taken: "
        "the three models share networks so that only the exploration differs)",
        "ddpg_defaults": "paper text (the baseline 'follows exactly as in [20]'): Lillicrap et al.'s critic (the action at "
        "its second layer, L2 1e-2), final layers U(+-3e-3), OU theta 0.15 sigma 0.2; its OU time step 1 is ours "
        "(Lillicrap gives none; saac.paper.DDPGHyperparams says why)",
        "learning_rate": "cited paper (Lillicrap et al. 2016: the actor's 1e-4)",
        "critic_learning_rate": "cited paper (Lillicrap et al. 2016: the critic's 1e-3)",
        **dict.fromkeys(["tau", "batch_size", "buffer_size", "gamma"], "cited paper (Lillicrap et al. 2016)"),
        "neg_log_var": "paper code (s = 4 in its published A3C runs; its DDPG value is in the appendix we do not have)",
        "solve_at": "paper text (Table 4: 300+ counts as solved)",
        "solve_episodes": "env's spec (Gymnasium's reward_threshold 300, which Gym's leaderboard reads as an average "
        "over 100 consecutive episodes; the paper's text gives no count): 100 greedy episodes from the validation seed",
        "n_steps": "SB2's DDPG (100 env steps per cycle)",
        "model_policy_kwargs": "ours: SDDPG keeps torch's final-layer init, since Lillicrap's U(+-3e-3) scales the "
        "activation noise reaching the action by ~20x (behaviour-action std at init 0.0018 with it, 0.035 without, DDPG's "
        "OU 0.378); the other settings are Lillicrap's for all three",
    },
    "ddpg-explore": {
        "models": "issue 20, part 3 (the paper's DDPG family with SB3's TD3 beside it: DDPG, SDDPG, PN-DDPG, TD3, SA-TD3)",
        "envs": "issue 20, part 3 (a sparse-reward env where exploration decides, and one that fits the CPUs)",
        "runs": "issue 20 (5 runs, for power)",
        "env_frames": "ours (what fits about 2 hours of the 2-core machine; the preset's docstring has the numbers)",
        "frames": "ours (the largest of env_frames; each env runs its own)",
        "env_solve_at": "env's spec (Gymnasium's reward_threshold: 90 for MountainCarContinuous-v0, 200 for "
        "LunarLanderContinuous-v3)",
        "solve_episodes": "env's spec (Gym's 'average over 100 consecutive episodes'): 100 greedy episodes from the "
        "validation seed",
        "ddpg_defaults": "paper text (the baseline 'follows exactly as in [20]'): Lillicrap et al.'s critic, final "
        "layers, OU; for DDPG, SDDPG and PN-DDPG",
        "learning_rate": "cited paper (Lillicrap et al. 2016: the actor's 1e-4), every model",
        "critic_learning_rate": "cited paper (Lillicrap et al. 2016: the critic's 1e-3), every model",
        **dict.fromkeys(["tau", "batch_size", "buffer_size", "gamma"], "cited paper (Lillicrap et al. 2016)"),
        "net_arch": "cited paper (Plappert et al. 2018: 64, 64; Lillicrap's 400, 300 trains 2.4x slower here)",
        "neg_log_var": "paper code (s = 4 in its published A3C runs)",
        "n_steps": "SB2's DDPG (100 env steps per cycle)",
        "model_policy_kwargs": "ours: the SA actors keep torch's final-layer init (the ddpg preset's reason)",
    },
    "acer": {
        "models": "paper text (section 4.2: ACER, SACER, NoisyNet-ACER)",
        "envs": "paper text (Table 4: CarRacing with discretised actions)",
        "updates": "paper text (Table 4: the median best score within 10K iterations)",
        "solve_at": "paper text (Table 4: training stops once the validation average over 10 runs reaches 900)",
        "stop_when_solved": "paper text (Table 4)",
        "val_episodes": "paper text (Table 4: the validation average over 10 runs)",
        "solve_episodes": "paper text (section 5.3: solved once the average validation score over 10 random runs >= 900)",
        **dict.fromkeys(
            ["learning_rate", "n_steps", "gamma", "ent_coef", "max_grad_norm", "replay_ratio"],
            "ACER's common defaults (Wang et al. 2017; the paper's appendix is not in our text)",
        ),
        "env_kwargs": "paper text (section 5.1: the observations include 'a black bar containing other driving "
        "information'): cut_bar=False keeps CarRacing's indicator bar",
        "n_envs": "cited paper (Wang et al. 2017: 16 actor-learner threads; the paper's A3C-LSTM ran 64): 16 x 20 steps "
        "an iteration, 10K iterations = 3.2M frames",
        "model_policy_kwargs": "paper text (section 4.2: SACER follows the protocol of A3C-LSTM): an LSTMCell of 512 "
        "(paper code's A3C-LSTM width) in every ACER model",
        "lstm_hidden_size": "paper code (A3C-LSTM's 512); the ACER models take theirs from model_policy_kwargs",
        "lr_schedule": "reference code (OpenAI baselines' ACER: lrschedule='linear', to 0 over the budget)",
        "learning_starts": "reference code (baselines' ACER: replay_start=10000; it counts per env, ours all envs' transitions)",
        "buffer_size": "reference code (baselines' ACER: 50000; it counts per env, ours all envs' transitions: "
        "16 x 50k float frames would take 62 GB)",
        "replay_noise": "ours (the exact importance weight over SACER's (eps, a); the paper's appendix is not in our text)",
        "table_scheme": "paper text (SACER follows SA3C's protocol: vote over 5)",
    },
    "minatar-study": {
        "models": "paper text (section 5: A3C-LSTM, SA3C, FSA3C, HPA3C, NoisyNet-A3C)",
        "envs": "MinAtar (Young & Tian 2019): its five games",
        "runs": "ours (5, so that a difference of the paper's size shows; the paper: 3)",
        "frames": "ours (2M per run, what fits this machine; MinAtar: 5M)",
        "n_envs": "ours (the batch sweep in docs/results/minatar_batch: 16 envs beat 64 at equal frames and equal wall time)",
        "learning_rate": "ours (the batch sweep in docs/results/minatar_batch)",
        "n_steps": "ours (the batch sweep in docs/results/minatar_batch)",
        "neg_log_var": "paper code (s = 4 in its published runs): SA3C, FSA3C and HPA3C's prior",
        "model_policy_kwargs": "paper text (section 5.2: HPA3C with concatenated ReLU)",
        "env_table_scheme": "paper text (Table 2, footnote 2: 1 sample for Freeway)",
        "schemes": "paper text (Table 3: MAP, one sample, vote over 5; vote over 50 left out for time)",
        "trunk": "MinAtar's network (16 3x3 filters, a 128 layer)",
        "lstm_hidden_size": "ours (128, to match MinAtar's network)",
        "head_dim": "ours (128, to match MinAtar's network)",
        "gamma": "MinAtar (0.99)",
        "val_every": "ours (every ~100k frames)",
    },
    "acer-minatar": _ACER_MINATAR_SOURCES,
    "acer-minatar-t5": {
        **_ACER_MINATAR_SOURCES,
        "n_steps": "the A3C study's t_max 5 (minatar-study): at ACER's 20 (acer-minatar) the family barely learned Asterix "
        "in 2M frames (docs/results/acer_minatar_t20), one ACER run at 5 reached A3C-LSTM's score there",
        "val_every": "ours (every 99,840 frames, where acer-minatar validates)",
    },
    "dqn": {
        "models": "ours (SB3's DQN with epsilon-greedy, SA-DQN, NoisyNet-DQN as Fortunato et al. 2018); the exploration "
        "controls: Greedy-DQN (DQN's network acting greedily after the random frames: no epsilon, no noise) and Eps10k-DQN "
        "(epsilon 1 -> 0.01 over the 10k frames after the random ones), ours, so that the noise variants are compared "
        "with a DQN that does not spend most of the budget at random",
        "envs": "ours: two MinAtar games with published DQN curves (Young & Tian 2019) whose rewards come from the first "
        "episodes, the games of the A3C family's MinAtar study",
        "env_kwargs": "saac's ids: MinAtar's sticky actions 0.1 and difficulty ramping, each game's minimal action set "
        "(MinAtar's published curves: all 6 actions)",
        "frames": "MinAtar (examples/dqn.py: NUM_FRAMES 5M)",
        "n_envs": "MinAtar (examples/dqn.py: one env)",
        "n_steps": "MinAtar (examples/dqn.py: TRAINING_FREQ 1, an update every frame)",
        "gradient_steps": "MinAtar (examples/dqn.py: one minibatch per update)",
        "learning_rate": "MinAtar (examples/dqn.py: STEP_SIZE 2.5e-4)",
        "gamma": "MinAtar (examples/dqn.py: GAMMA 0.99)",
        "buffer_size": "MinAtar (examples/dqn.py: REPLAY_BUFFER_SIZE 100k)",
        "batch_size": "MinAtar (examples/dqn.py: BATCH_SIZE 32)",
        "learning_starts": "MinAtar (examples/dqn.py: REPLAY_START_SIZE 5000 uniformly random frames)",
        "dqn_defaults": "MinAtar (examples/dqn.py): centered RMSprop alpha 0.95, momentum 0.95, eps 0.01; the Huber loss; "
        "the target copied every 1000 frames; DQN's epsilon 1 -> 0.1 over the 100k frames after the random ones "
        "(SA-DQN and NN-DQN: epsilon 0, the noise explores); no gradient clipping",
        "trunk": "MinAtar (examples/dqn.py: one 16-filter 3x3 conv, stride 1)",
        "net_arch": "MinAtar (examples/dqn.py: one 128-unit hidden layer; SA-DQN's SA layer, NN-DQN's noisy layer)",
        "neg_log_var": "paper code (s = 4 in its published runs)",
        "schemes": "paper text (Table 3: MAP, one sample, vote over 5; vote over 50 left out for time)",
        "table_scheme": "ours: the greedy MAP policy (mean weights for NN-DQN), whose values SA-DQN's update learns",
        "tau": "unused by the DQN family (the target network is copied every 1000 frames: dqn_defaults)",
        "max_grad_norm": "unused by the DQN family (dqn_defaults: no gradient clipping, as MinAtar)",
    },
    "minatar": {
        "envs": "MinAtar (Young & Tian 2019): three of its five games",
        "trunk": "MinAtar's network (16 3x3 filters, a 128 layer)",
        "lstm_hidden_size": "ours (128, to match MinAtar's network)",
        "head_dim": "ours (128, to match MinAtar's network)",
        "gamma": "MinAtar (0.99)",
        "frames": "MinAtar (5M frames)",
        "learning_rate": "ours (a sweep of A3C-LSTM on Breakout, see PRESETS' docstring)",
        "n_steps": "ours (a sweep of A3C-LSTM on Breakout, see PRESETS' docstring)",
    },
}
"""Where each preset's settings come from: the paper's text, its public code, another paper, or
ours where they are silent (``python -m saac.bench presets`` prints them). A setting a preset does
not name keeps ``ProtocolConfig``'s default, ours."""


def preset_table(preset: str) -> list[tuple[str, Any, str]]:
    """``(setting, value, source)`` for every setting of ``preset``."""
    validation.choice("preset", preset, sorted(PRESETS))
    cfg, given, sources = from_preset(preset), PRESETS[preset], SOURCES.get(preset, {})
    rows = []
    for f in dataclasses.fields(ProtocolConfig):
        if f.name == "frames" and cfg.updates is not None:
            source = "unused (the budget is given in updates)"
        elif f.name in sources:
            source = sources[f.name]
        elif f.name in given:
            source = "ours (set by the preset)"
        else:
            source = "ours (ProtocolConfig's default)"
        rows.append((f.name, getattr(cfg, f.name), source))
    return rows


def check_env(env_id: str, env_kwargs: dict[str, Any]) -> gym.Env:
    """Makes the env once, so a bad id or keyword fails before training; returns it."""
    if not isinstance(env_id, str) or not env_id:
        raise ValueError(f"env must be a Gymnasium id, got {env_id!r}")
    module, _, name = env_id.rpartition(":")
    if module:  # gymnasium.make imports 'pkg' of 'pkg:ns/Env-v0' first; gymnasium.spec does not
        try:
            importlib.import_module(module)
        except ImportError as e:
            raise ValueError(f"env {env_id!r}: its module {module!r} cannot be imported ({e})") from None
    try:
        gym.spec(name)
    except gym.error.Error as e:  # NamespaceNotFound, NameNotFound, VersionNotFound, a malformed id, ...
        raise ValueError(
            f"env {env_id!r} is not a registered Gymnasium id ({e}); use 'pkg:ns/Env-v0' to import pkg first"
        ) from None
    try:
        env = gym.make(env_id, **env_kwargs)
    except TypeError as e:
        raise ValueError(f"env_kwargs {env_kwargs!r} do not fit {env_id!r}: {e}") from None
    if not isinstance(env.action_space, (spaces.Discrete, spaces.Box)):
        env.close()
        raise ValueError(f"env {env_id!r} has action space {env.action_space}; the protocol supports Discrete and Box")
    return env


def validate(cfg: ProtocolConfig, make_envs: bool = True) -> None:
    """Every check that can fail, before anything is trained or written."""
    validation.names("model", cfg.models, sorted(MODELS))
    if not isinstance(cfg.envs, list) or not cfg.envs or len(set(cfg.envs)) != len(cfg.envs):
        raise ValueError(f"envs must be a non-empty list of Gymnasium ids without repeats, got {cfg.envs!r}")
    if not isinstance(cfg.schemes, list) or not cfg.schemes or len(set(cfg.schemes)) != len(cfg.schemes):
        raise ValueError(f"schemes must be a non-empty list without repeats, got {cfg.schemes!r}")
    if not isinstance(cfg.env_kwargs, dict):
        raise ValueError(f"env_kwargs must be a dict (JSON object), got {cfg.env_kwargs!r}")
    if cfg.updates is not None:
        validation.integer("updates (the training budget)", cfg.updates, low=1)
    else:
        validation.integer("frames (the training budget)", cfg.frames, low=1)
    for name in ("runs", "n_envs", "n_steps", "val_every", "val_episodes", "test_seeds", "test_episodes", "variance_steps"):
        validation.integer(name, getattr(cfg, name), low=1)
    for name in ("seed", "variance_checkpoints", "vote_states"):
        validation.integer(name, getattr(cfg, name), low=0)
    validation.integer("variance_samples", cfg.variance_samples, low=2)
    validation.integer("lstm_hidden_size", cfg.lstm_hidden_size, low=2)
    validation.integer("head_dim", cfg.head_dim, low=2)
    validation.integer("buffer_size", cfg.buffer_size, low=1)
    validation.integer("batch_size", cfg.batch_size, low=1)
    validation.integer("learning_starts", cfg.learning_starts, low=0)
    validation.number("tau", cfg.tau, low=0.0, low_open=True, high=1.0)
    validation.number("replay_ratio", cfg.replay_ratio, low=0.0)
    if cfg.gradient_steps != -1:
        validation.integer("gradient_steps (-1, or an int >= 1)", cfg.gradient_steps, low=1)
    if cfg.solve_at is not None:
        validation.number("solve_at", cfg.solve_at)
    _check_mapping("env_solve_at", cfg.env_solve_at)
    for env_id, score in cfg.env_solve_at.items():
        validation.number(f"env_solve_at[{env_id!r}]", score)
    _check_mapping("env_frames", cfg.env_frames)
    for env_id, frames in cfg.env_frames.items():
        validation.integer(f"env_frames[{env_id!r}] (the training budget)", frames, low=1)
    validation.boolean("stop_when_solved", cfg.stop_when_solved)
    validation.optional_integer("solve_episodes", cfg.solve_episodes, low=1)
    validation.choice("ddpg_defaults", cfg.ddpg_defaults, DDPG_DEFAULTS)
    validation.choice("dqn_defaults", cfg.dqn_defaults, DQN_DEFAULTS)
    if cfg.critic_learning_rate is not None:
        validation.number("critic_learning_rate", cfg.critic_learning_rate, low=0.0, low_open=True)
    if cfg.stop_when_solved and any(cfg.for_env(e).solve_at is None for e in cfg.envs):
        raise ValueError(
            "stop_when_solved needs solve_at (the validation mean that counts as solved) for every env, "
            f"or env_solve_at naming each env without it; envs: {cfg.envs}"
        )
    validation.optional_integer("max_eval_steps", cfg.max_eval_steps, low=1)
    if cfg.vote_steps is not None:
        if not cfg.vote_steps or not isinstance(cfg.vote_steps, list):
            raise ValueError(f"vote_steps must be none or a non-empty list of ints >= 0, got {cfg.vote_steps!r}")
        validation.int_list("vote_steps", cfg.vote_steps, low=0)
    if cfg.net_arch is not None:
        validation.int_list("net_arch", cfg.net_arch, low=1)
    if cfg.trunk is not None:
        validation.choice("trunk", cfg.trunk, tuple(TRUNKS))
    _check_mapping("env_trunk", cfg.env_trunk)
    for env_id, trunk in cfg.env_trunk.items():
        validation.choice(f"env_trunk[{env_id!r}]", trunk, tuple(TRUNKS))
    _check_mapping("env_table_scheme", cfg.env_table_scheme)
    for env_id, scheme in cfg.env_table_scheme.items():  # envs not run here may be named (a preset's Freeway)
        if env_id in cfg.envs and scheme not in cfg.schemes:
            raise ValueError(f"env_table_scheme[{env_id!r}] must be one of schemes {cfg.schemes}, got {scheme!r}")
    _check_mapping("model_policy_kwargs", cfg.model_policy_kwargs)
    for model, kwargs in cfg.model_policy_kwargs.items():
        validation.choice("model_policy_kwargs: a model", model, sorted(MODELS))
        if not isinstance(kwargs, dict) or not all(isinstance(k, str) for k in kwargs):
            raise ValueError(f"model_policy_kwargs[{model!r}] must be a dict of policy settings, got {kwargs!r}")
    validation.number("learning_rate", cfg.learning_rate, low=0.0, low_open=True)
    validation.number("gamma", cfg.gamma, low=0.0, high=1.0)
    validation.number("gae_lambda", cfg.gae_lambda, low=0.0, high=1.0)
    validation.number("ent_coef", cfg.ent_coef, low=0.0)
    validation.number("vf_coef", cfg.vf_coef, low=0.0)
    validation.number("max_grad_norm", cfg.max_grad_norm, low=0.0, low_open=True)
    if cfg.clip_reward is not None:
        validation.number("clip_reward", cfg.clip_reward, low=0.0, low_open=True)
    if cfg.neg_log_var is not None:
        validation.number("neg_log_var", cfg.neg_log_var)
    for s in cfg.schemes:
        parse_scheme(s)
    if cfg.table_scheme not in cfg.schemes:
        raise ValueError(f"table_scheme must be one of schemes {cfg.schemes}, got {cfg.table_scheme!r}")
    if make_envs:
        specs = [model_spec(m) for m in cfg.models]
        for env_id in cfg.envs:
            env = check_env(env_id, cfg.env_kwargs)
            try:
                for spec in specs:
                    if spec.off_policy and not isinstance(env.action_space, spaces.Box):
                        raise ValueError(
                            f"model {spec.name!r} needs a Box (continuous) action space; env {env_id!r} has {env.action_space}"
                        )
                    if spec.discrete_only and not isinstance(env.action_space, spaces.Discrete):
                        raise ValueError(
                            f"model {spec.name!r} needs a Discrete action space; env {env_id!r} has {env.action_space}"
                        )
                    if spec.name in cfg.model_policy_kwargs:
                        _check_policy(cfg, spec, env_id, env)
            finally:
                env.close()


def policy_kwargs_of(cfg: ProtocolConfig, spec: ModelSpec, env_id: str) -> dict[str, Any]:
    """The policy settings a model trains with on ``env_id``: its variant's, the protocol's
    common ones, then the model's own (``model_policy_kwargs``), which win."""
    kw: dict[str, Any] = dict(spec.policy_kwargs)
    if cfg.neg_log_var is not None and spec.stochastic_activation:
        kw["neg_log_var"] = cfg.neg_log_var
    if spec.recurrent:
        kw.update(lstm_hidden_size=cfg.lstm_hidden_size, head_dim=cfg.head_dim)
    elif not spec.off_policy and not spec.value_based:  # the DDPG actor's and the Q-network's SA layer: net_arch[-1]
        kw.update(latent_dim=cfg.head_dim)
    if cfg.net_arch is not None:
        kw["net_arch"] = list(cfg.net_arch)
    trunk = cfg.trunk_of(env_id)
    if trunk is not None:
        kw["features_extractor_class"] = TRUNKS[trunk]
    kw.update(cfg.model_policy_kwargs.get(spec.name, {}))
    return kw


def _check_policy(cfg: ProtocolConfig, spec: ModelSpec, env_id: str, env: gym.Env) -> None:
    """Builds the policy of a model with its own settings once, so that a setting it does not
    take fails here, naming model_policy_kwargs."""
    variant = variant_of(spec)
    try:
        kwargs = {**variant.policy_kwargs, **policy_kwargs_of(cfg, spec, env_id)}
        variant.policy(env.observation_space, env.action_space, lambda _: 1e-3, **kwargs)
    except (TypeError, ValueError) as e:
        raise ValueError(
            f"model_policy_kwargs[{spec.name!r}] = {cfg.model_policy_kwargs[spec.name]!r} do not fit {spec.policy!r} on {env_id!r}: {e}"
        ) from None


def _check_mapping(name: str, value: Any) -> None:
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise ValueError(f"{name} must be a dict (JSON object) with string keys, got {value!r}")


def from_preset(preset: str = "short", **overrides: Any) -> ProtocolConfig:
    validation.choice("preset", preset, sorted(PRESETS))
    unknown = set(overrides) - {f.name for f in dataclasses.fields(ProtocolConfig)}
    if unknown:
        raise ValueError(
            f"unknown protocol settings {sorted(unknown)}; known: {[f.name for f in dataclasses.fields(ProtocolConfig)]}"
        )
    return ProtocolConfig(**{**PRESETS[preset], **overrides})


__all__ = [
    "MODELS",
    "PRESETS",
    "SOURCES",
    "TRUNKS",
    "ProtocolConfig",
    "preset_table",
    "check_env",
    "from_preset",
    "policy_kwargs_of",
    "validate",
]
