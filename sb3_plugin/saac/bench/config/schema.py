"""The protocol's settings: :class:`ProtocolConfig`, one schema with a default for every setting
of every family."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from saac.defaults import PAPER_A3C

SETTINGS_FAMILIES = ("a3c", "a2c", "ddpg", "acer", "dqn")
"""The families whose algorithm settings :class:`ProtocolConfig` holds beside the protocol's own:
``a3c`` (``RecurrentA2C``), ``a2c`` (the feed-forward ``A2C`` and ``PPO``), ``ddpg`` (``DDPG``,
``TD3``), ``acer`` and ``dqn`` (``DQN``, ``QRDQN``)."""


FAMILY_NAMES = {"a3c": "A3C-family", "a2c": "A2C/PPO", "ddpg": "DDPG/TD3", "acer": "ACER-family", "dqn": "DQN/QR-DQN"}
"""Each of ``SETTINGS_FAMILIES`` as the CLI's help names it."""


def _used_by(*families: str) -> dict[str, tuple[str, ...]]:
    """A field's metadata: the families whose models read it (a field without it is the protocol's own)."""
    assert all(f in SETTINGS_FAMILIES for f in families), families
    return {"families": families}


@dataclass
class ProtocolConfig:
    """What ``saac.bench run`` trains and how it validates and tests (paper section 5.2).

    The defaults are the ``short`` preset's: a short protocol on a memory task with the MLP
    trunk. The other presets (``PRESETS``) live one module per family, each preset's values
    beside their sources and its rationale: ``saac.bench.config.a3c`` (``short``, ``demo``,
    ``paper``, ``minatar``, ``minatar-study``), ``saac.bench.config.ddpg`` (``ddpg``,
    ``ddpg-explore``), ``saac.bench.config.acer`` (``acer``, ``acer-minatar``,
    ``acer-minatar-t5``) and ``saac.bench.config.dqn`` (``dqn``). Each setting's source:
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
    gae_lambda: float = field(default=PAPER_A3C.gae_lambda, metadata=_used_by("a3c", "a2c"))
    """GAE tau."""
    ent_coef: float = field(default=PAPER_A3C.ent_coef, metadata=_used_by("a3c", "a2c", "acer"))
    """entropy weight."""
    vf_coef: float = field(default=PAPER_A3C.vf_coef, metadata=_used_by("a3c"))
    """value weight of the recurrent models, the paper's (policy + 5 value) / T (feed-forward models keep SB3 A2C's)."""
    max_grad_norm: float = field(default=PAPER_A3C.max_grad_norm, metadata=_used_by("a3c", "acer"))
    """gradient-norm clip of the recurrent models (feed-forward models keep SB3 A2C's)."""
    clip_reward: float | None = field(default=None, metadata=_used_by("a3c"))
    """clip training rewards to [-c, c] (the paper: 1 on Atari); none for off."""
    lstm_hidden_size: int = field(default=64, metadata=_used_by("a3c"))
    """LSTM width of the recurrent models (the paper: 512)."""
    head_dim: int = field(default=64, metadata=_used_by("a3c", "a2c", "acer"))
    """width of cat[x, z] read by the heads (the paper: 1024): the policies' sa_width in the A3C-LSTM, A2C / PPO and ACER models (the DDPG and DQN families' SA layer is net_arch[-1])."""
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
    lstm_init: str = field(default="xavier", metadata=_used_by("a3c"))
    """the A3C family's LSTM initialisation: 'xavier' (Glorot-uniform, zero biases) or 'torch' (LSTMCell's own, the paper code's)."""
    prob_clamp: float | None = field(default=None, metadata=_used_by("a3c"))
    """the A3C family's update reads log and entropy of the action probabilities clamped to [c, 1 - c] (the paper code's c = 1e-6); none for the exact log-softmax."""
    loss_norm: str = field(default="rollout", metadata=_used_by("a3c"))
    """the A3C family's loss divisor: 'rollout' (every env's steps by t_max) or 'episode' (the paper code's: each piece of an episode in a rollout by its own length)."""
    val_every: int = 10
    """validate every this many updates (protocol step 2; the paper: 100)."""
    val_episodes: int = 32
    """greedy episodes per validation, all from the validation seed (the paper: 1)."""
    val_scheme: str = "map"
    """the inference scheme of the stochastic-activation models' validation episodes: 'map', or 'sample' (greedy on one sampled activation, the paper code's)."""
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
    """the steps Fig. 3 shows instead (those past the episode's end or max_eval_steps are dropped); none for vote_states."""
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
    buffer_size: int = field(default=1_000_000, metadata=_used_by("ddpg", "dqn", "acer"))
    """replay buffer size of the off-policy (DDPG family) models."""
    batch_size: int = field(default=256, metadata=_used_by("ddpg", "dqn"))
    """replay batch of the off-policy models."""
    learning_starts: int = field(default=10_000, metadata=_used_by("ddpg", "dqn", "acer"))
    """env steps of uniform random actions before the off-policy models train."""
    tau: float = field(default=0.005, metadata=_used_by("ddpg"))
    """target-network soft-update rate of the off-policy models."""
    critic_learning_rate: float | None = field(default=None, metadata=_used_by("ddpg"))
    """the critic's learning rate of the off-policy models (learning_rate is then the actor's); none: the model's default (learning_rate for SB3's settings)."""
    ddpg_defaults: str = field(default="sb3", metadata=_used_by("ddpg"))
    """saac.DDPG's defaults for what the protocol does not set: 'sb3' or 'lillicrap' (Lillicrap et al.'s critic, final-layer init, critic L2, OU dt 1)."""
    dqn_defaults: str = field(default="sb3", metadata=_used_by("dqn"))
    """saac.DQN's / saac.QRDQN's defaults for what the protocol does not set: 'sb3' or 'minatar' (MinAtar's DQN: centered RMSprop, target copied every 1000 steps, epsilon 1 -> 0.1 over the 100k steps after learning_starts, no gradient clipping)."""
    gradient_steps: int = field(default=-1, metadata=_used_by("ddpg", "dqn"))
    """gradient steps per iteration of the off-policy models (-1: as many as env steps collected)."""
    replay_ratio: float = field(default=4.0, metadata=_used_by("acer"))
    """replayed updates per on-policy update of the ACER family (a Poisson draw)."""
    replay_noise: str = field(default="stored", metadata=_used_by("acer"))
    """SACER's activations in a replayed update: 'stored' (exact importance weights) or 'fresh' (saac.ACER's replay_noise)."""
    lr_schedule: str = field(default="constant", metadata=_used_by("acer"))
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
        """The training budget in updates: ``updates``, else ``frames`` rounded up to whole updates."""
        if self.updates is not None:
            return self.updates
        return math.ceil(self.frames / (self.n_envs * self.n_steps))

    @property
    def total_frames(self) -> int:
        """The env steps of ``total_updates`` updates."""
        return self.total_updates * self.n_envs * self.n_steps

    def identity(self, families: Iterable[str] | None = None) -> dict[str, Any]:
        """The settings two calls on one results folder must share (the set of models, envs
        and runs may grow): the protocol's own and, with ``families``, only those families'
        algorithm settings (:func:`settings_families`; None: every family's)."""
        d = dataclasses.asdict(self)
        for key in ("models", "envs", "runs"):
            d.pop(key)
        if families is not None:
            keep = set(families)
            d = {k: v for k, v in d.items() if read_by(k, keep)}
        return d


FAMILY_SETTINGS: dict[str, tuple[str, ...]] = {
    f.name: f.metadata["families"] for f in dataclasses.fields(ProtocolConfig) if "families" in f.metadata
}
"""Each family-specific setting of :class:`ProtocolConfig` and the families that read it; every
other setting is the protocol's own (budget, validation, tests, probes, seeds) or common to all
families (the envs, the rollout, the learning rate, the network's trunk)."""


def read_by(setting: str, families: Iterable[str]) -> bool:
    """Whether a run of one of ``families`` reads ``setting``: a protocol setting always, a
    family-specific one (:data:`FAMILY_SETTINGS`) when one of its families is among them."""
    own = FAMILY_SETTINGS.get(setting)
    return not own or not set(own).isdisjoint(families)


__all__ = ["FAMILY_NAMES", "FAMILY_SETTINGS", "SETTINGS_FAMILIES", "ProtocolConfig", "read_by"]
