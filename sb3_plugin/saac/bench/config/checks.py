"""The checks that run before any training starts: :func:`validate` (every setting of a
config) and :func:`check_env` (an env id and its keywords)."""

from __future__ import annotations

import importlib
from typing import Any

import gymnasium as gym
from gymnasium import spaces

from saac import validation
from saac.algos.recurrent_a2c.recurrent_a2c import LOSS_NORMS
from saac.bench.config.schema import ProtocolConfig
from saac.bench.config.wiring import TRUNKS, _check_policy
from saac.bench.models import MODELS, model_spec
from saac.defaults import DDPG_DEFAULTS, DQN_DEFAULTS
from saac.eval.episodes import parse_scheme
from saac.policies.recurrent import LSTM_INITS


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
    """Every check that can fail, before anything is trained or written; with ``make_envs``,
    each env is made once and every model's fit to it checked."""
    _check_lists(cfg)
    _check_counts(cfg)
    _check_replay(cfg)
    _check_solving(cfg)
    _check_family_defaults(cfg)
    _check_stop_when_solved(cfg)
    _check_episodes(cfg)
    _check_networks(cfg)
    _check_env_table_scheme(cfg)
    _check_model_policy_kwargs(cfg)
    _check_learning(cfg)
    _check_schemes(cfg)
    if make_envs:
        _check_models_on_envs(cfg)


def _check_lists(cfg: ProtocolConfig) -> None:
    """The models, envs and schemes (non-empty, no repeats) and the envs' keywords."""
    validation.names("model", cfg.models, sorted(MODELS))
    if not isinstance(cfg.envs, list) or not cfg.envs or len(set(cfg.envs)) != len(cfg.envs):
        raise ValueError(f"envs must be a non-empty list of Gymnasium ids without repeats, got {cfg.envs!r}")
    if not isinstance(cfg.schemes, list) or not cfg.schemes or len(set(cfg.schemes)) != len(cfg.schemes):
        raise ValueError(f"schemes must be a non-empty list without repeats, got {cfg.schemes!r}")
    if not isinstance(cfg.env_kwargs, dict):
        raise ValueError(f"env_kwargs must be a dict (JSON object), got {cfg.env_kwargs!r}")


def _check_counts(cfg: ProtocolConfig) -> None:
    """The training budget, the counts of runs, envs, steps, episodes and seeds, and the widths."""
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


def _check_replay(cfg: ProtocolConfig) -> None:
    """The replay settings: buffer, batch, random start, target rate, replay ratio, gradient steps."""
    validation.integer("buffer_size", cfg.buffer_size, low=1)
    validation.integer("batch_size", cfg.batch_size, low=1)
    validation.integer("learning_starts", cfg.learning_starts, low=0)
    validation.number("tau", cfg.tau, low=0.0, low_open=True, high=1.0)
    validation.number("replay_ratio", cfg.replay_ratio, low=0.0)
    if cfg.gradient_steps != -1:
        validation.integer("gradient_steps (-1, or an int >= 1)", cfg.gradient_steps, low=1)


def _check_solving(cfg: ProtocolConfig) -> None:
    """The solve thresholds (common and per env), the per-env budgets, stop_when_solved's type and
    solve_episodes."""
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


def _check_family_defaults(cfg: ProtocolConfig) -> None:
    """The DDPG and DQN families' named defaults and the critic's learning rate."""
    validation.choice("ddpg_defaults", cfg.ddpg_defaults, DDPG_DEFAULTS)
    validation.choice("dqn_defaults", cfg.dqn_defaults, DQN_DEFAULTS)
    if cfg.critic_learning_rate is not None:
        validation.number("critic_learning_rate", cfg.critic_learning_rate, low=0.0, low_open=True)


def _check_stop_when_solved(cfg: ProtocolConfig) -> None:
    """Stopping once solved needs a threshold on every env."""
    if cfg.stop_when_solved and any(cfg.for_env(e).solve_at is None for e in cfg.envs):
        raise ValueError(
            "stop_when_solved needs solve_at (the validation mean that counts as solved) for every env, "
            f"or env_solve_at naming each env without it; envs: {cfg.envs}"
        )


def _check_episodes(cfg: ProtocolConfig) -> None:
    """The cut of evaluation episodes and the steps Fig. 3 shows."""
    validation.optional_integer("max_eval_steps", cfg.max_eval_steps, low=1)
    if cfg.vote_steps is not None:
        if not cfg.vote_steps or not isinstance(cfg.vote_steps, list):
            raise ValueError(f"vote_steps must be none or a non-empty list of ints >= 0, got {cfg.vote_steps!r}")
        validation.int_list("vote_steps", cfg.vote_steps, low=0)


def _check_networks(cfg: ProtocolConfig) -> None:
    """The MLP widths and the features extractors, common and per env."""
    if cfg.net_arch is not None:
        validation.int_list("net_arch", cfg.net_arch, low=1)
    if cfg.trunk is not None:
        validation.choice("trunk", cfg.trunk, tuple(TRUNKS))
    _check_mapping("env_trunk", cfg.env_trunk)
    for env_id, trunk in cfg.env_trunk.items():
        validation.choice(f"env_trunk[{env_id!r}]", trunk, tuple(TRUNKS))


def _check_env_table_scheme(cfg: ProtocolConfig) -> None:
    """Each env's Table 2 scheme is one of the schemes tested."""
    _check_mapping("env_table_scheme", cfg.env_table_scheme)
    for env_id, scheme in cfg.env_table_scheme.items():  # envs not run here may be named (a preset's Freeway)
        if env_id in cfg.envs and scheme not in cfg.schemes:
            raise ValueError(f"env_table_scheme[{env_id!r}] must be one of schemes {cfg.schemes}, got {scheme!r}")


def _check_model_policy_kwargs(cfg: ProtocolConfig) -> None:
    """Each model's own policy settings name a known model and are a dict of settings."""
    _check_mapping("model_policy_kwargs", cfg.model_policy_kwargs)
    for model, kwargs in cfg.model_policy_kwargs.items():
        validation.choice("model_policy_kwargs: a model", model, sorted(MODELS))
        if not isinstance(kwargs, dict) or not all(isinstance(k, str) for k in kwargs):
            raise ValueError(f"model_policy_kwargs[{model!r}] must be a dict of policy settings, got {kwargs!r}")


def _check_learning(cfg: ProtocolConfig) -> None:
    """The learning rate, discount, GAE, loss weights, clips and the activation noise's s."""
    validation.number("learning_rate", cfg.learning_rate, low=0.0, low_open=True)
    validation.number("gamma", cfg.gamma, low=0.0, high=1.0)
    validation.number("gae_lambda", cfg.gae_lambda, low=0.0, high=1.0)
    validation.number("ent_coef", cfg.ent_coef, low=0.0)
    validation.number("vf_coef", cfg.vf_coef, low=0.0)
    validation.number("max_grad_norm", cfg.max_grad_norm, low=0.0, low_open=True)
    if cfg.clip_reward is not None:
        validation.number("clip_reward", cfg.clip_reward, low=0.0, low_open=True)
    validation.choice("lstm_init", cfg.lstm_init, LSTM_INITS)
    validation.choice("loss_norm", cfg.loss_norm, LOSS_NORMS)
    if cfg.prob_clamp is not None and not (0 < validation.number("prob_clamp", cfg.prob_clamp, low=0.0, low_open=True) < 0.5):
        raise ValueError(f"prob_clamp must be none or a number in (0, 0.5), got {cfg.prob_clamp!r}")
    if cfg.neg_log_var is not None:
        validation.number("neg_log_var", cfg.neg_log_var)


def _check_schemes(cfg: ProtocolConfig) -> None:
    """Every scheme parses, and Table 2's is one of them."""
    for s in cfg.schemes:
        parse_scheme(s)
    try:
        parse_scheme(cfg.val_scheme)
    except ValueError as e:
        raise ValueError(f"val_scheme: {e}") from None
    if cfg.table_scheme not in cfg.schemes:
        raise ValueError(f"table_scheme must be one of schemes {cfg.schemes}, got {cfg.table_scheme!r}")


def _check_models_on_envs(cfg: ProtocolConfig) -> None:
    """Makes each env once: every model fits its action space (the DDPG family: Box; the ACER and
    DQN families: Discrete), and a model with its own policy settings builds its policy."""
    specs = [model_spec(m) for m in cfg.models]
    for env_id in cfg.envs:
        env = check_env(env_id, cfg.env_kwargs)
        try:
            for spec in specs:
                if spec.ddpg_family and not isinstance(env.action_space, spaces.Box):
                    raise ValueError(
                        f"model {spec.name!r} needs a Box (continuous) action space; env {env_id!r} has {env.action_space}"
                    )
                if (spec.acer_family or spec.value_based) and not isinstance(env.action_space, spaces.Discrete):
                    raise ValueError(f"model {spec.name!r} needs a Discrete action space; env {env_id!r} has {env.action_space}")
                if spec.name in cfg.model_policy_kwargs:
                    _check_policy(cfg, spec, env_id, env)
        finally:
            env.close()


def _check_mapping(name: str, value: Any) -> None:
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise ValueError(f"{name} must be a dict (JSON object) with string keys, got {value!r}")


__all__ = ["check_env", "validate"]
