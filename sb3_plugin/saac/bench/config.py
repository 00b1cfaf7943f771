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
from saac.bench.models import MODELS, ModelSpec, model_spec
from saac.eval.episodes import parse_scheme
from saac.paper import PAPER_A3C
from saac.policies.minatar import MinAtarTrunk
from saac.policies.trunks import PaperConvTrunk


@dataclass
class ProtocolConfig:
    """What ``saac.bench run`` trains and how it validates and tests (paper section 5.2).

    The defaults (``PRESETS["short"]``) are a short protocol on a memory task with the MLP trunk;
    ``"demo"`` is the same with 2 runs per model; ``"paper"`` holds the paper's Atari settings
    (64 envs x 20 steps, 150k updates, LSTM 512); ``"ddpg"`` the DDPG family on BipedalWalker
    (Table 4's left half); ``"minatar"`` the A3C family on three MinAtar games with MinAtar's trunk.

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
    stop_when_solved: bool = False
    """stop a run's training once its validation mean reaches solve_at (then test its best checkpoint)."""
    buffer_size: int = 1_000_000
    """replay buffer size of the off-policy (DDPG family) models."""
    batch_size: int = 256
    """replay batch of the off-policy models."""
    learning_starts: int = 10_000
    """env steps of uniform random actions before the off-policy models train."""
    tau: float = 0.005
    """target-network soft-update rate of the off-policy models."""
    gradient_steps: int = -1
    """gradient steps per iteration of the off-policy models (-1: as many as env steps collected)."""
    replay_ratio: float = 4.0
    """replayed updates per on-policy update of the ACER family (a Poisson draw)."""

    def trunk_of(self, env_id: str) -> str | None:
        """The features extractor (a TRUNKS name) of ``env_id``'s models; none for the policy's default."""
        return self.env_trunk.get(env_id, self.trunk)

    def table_scheme_of(self, env_id: str) -> str:
        """The scheme of Table 2 for the stochastic-activation models on ``env_id``."""
        return self.env_table_scheme.get(env_id, self.table_scheme)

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


TRUNKS: dict[str, type] = {"paper": PaperConvTrunk, "minatar": MinAtarTrunk}
"""Features extractors a config may name (``trunk``)."""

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
        runs=3, updates=10_000, n_envs=1, n_steps=100, learning_rate=1e-3, gamma=0.99, tau=0.005,
        buffer_size=1_000_000, batch_size=256, learning_starts=10_000, gradient_steps=-1,
        net_arch=[400, 300], val_every=10, val_episodes=1, test_episodes=1, solve_at=300.0,
        schemes=["map", "sample", "vote5"], table_scheme="map", variance_checkpoints=0, vote_states=0,
    ),
    "acer": dict(
        models=["ACER", "SACER", "NN-ACER"], envs=["saac/CarRacing-v0"], env_kwargs={}, runs=3, updates=10_000, n_envs=1,
        n_steps=20, learning_rate=7e-4, gamma=0.99, ent_coef=0.01, max_grad_norm=10.0, buffer_size=50_000,
        learning_starts=1_000, replay_ratio=4.0, net_arch=None, head_dim=512, val_every=100, val_episodes=10, test_episodes=1,
        solve_at=900.0, stop_when_solved=True, schemes=["map", "sample", "vote5"], table_scheme="vote5", variance_checkpoints=0,
        vote_states=0,
    ),
    "minatar": dict(
        models=["A3C-LSTM", "SA3C", "NN-A3C"], envs=["saac/MinAtar-Breakout-v0", "saac/MinAtar-Freeway-v0", "saac/MinAtar-SpaceInvaders-v0"],
        env_kwargs={}, runs=3, frames=5_000_000, n_envs=16, n_steps=5, learning_rate=1e-3, gamma=0.99,
        lstm_hidden_size=128, head_dim=128, net_arch=None, trunk="minatar", val_every=1250, val_episodes=8, test_episodes=5,
    ),
}  # fmt: skip
"""Named starting points; flags given on the command line override them. The ``ddpg`` preset's
choices (the paper does not give them): an iteration of 100 env steps followed by 100 gradient
steps (SB2's DDPG collected 100 steps per cycle), SB3's DDPG defaults for the learning rate (one
for actor and critic), tau and batch, the DDPG paper's [400, 300] actor and critic, 10k random
steps first, a greedy validation episode every 10 iterations, 10k iterations (1M frames) as the
budget within which Table 4 reports the median iteration of solving (validation >= 300).

The ``acer`` preset: Table 4's right half, ACER, SACER and NN-ACER on ``saac/CarRacing-v0`` (the
discrete action table), 10k iterations of one env x 20 steps, stopped once the validation mean of
10 greedy episodes reaches 900; ACER's common defaults (Wang et al. 2017 and its reimplementations:
RMSprop 7e-4, replay ratio 4, c = 10, delta = 1, a 50k-transition buffer filled from 1000 on).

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
4.03 +- 0.31. Validation every 1250 updates is every 100k frames."""


_PAPER_CODE = "paper code (its public A3C-LSTM code)"
_OURS = "ours (the paper is silent)"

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
        "net_arch": "DDPG paper (Lillicrap et al.: 400, 300)",
        "solve_at": "BipedalWalker's solved threshold (300)",
        **dict.fromkeys(["learning_rate", "tau", "batch_size", "buffer_size"], "SB3's DDPG defaults"),
        "n_steps": "SB2's DDPG (100 env steps per cycle)",
    },
    "acer": {
        "models": "paper text (section 4.2: ACER, SACER, NoisyNet-ACER)",
        "envs": "paper text (Table 4: CarRacing with discretised actions)",
        "updates": "paper text (Table 4: the median best score within 10K iterations)",
        "solve_at": "paper text (Table 4: training stops once the validation average over 10 runs reaches 900)",
        "stop_when_solved": "paper text (Table 4)",
        "val_episodes": "paper text (Table 4: the validation average over 10 runs)",
        **dict.fromkeys(
            ["learning_rate", "n_steps", "gamma", "ent_coef", "max_grad_norm", "buffer_size", "learning_starts", "replay_ratio"],
            "ACER's common defaults (Wang et al. 2017; the paper's appendix is not in our text)",
        ),
        "table_scheme": "paper text (SACER follows SA3C's protocol: vote over 5)",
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
    validation.boolean("stop_when_solved", cfg.stop_when_solved)
    if cfg.stop_when_solved and cfg.solve_at is None:
        raise ValueError("stop_when_solved needs solve_at (the validation mean that counts as solved)")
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
    elif not spec.off_policy:  # the DDPG actor's SA layer is its last hidden layer (net_arch)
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
    import saac  # the algorithms import the bench's modules' dependencies; late, as runner does

    algo = getattr(saac, spec.algo)
    policy = algo.policy_aliases.get(spec.policy) or getattr(saac, spec.policy)
    try:
        policy(env.observation_space, env.action_space, lambda _: 1e-3, **policy_kwargs_of(cfg, spec, env_id))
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
