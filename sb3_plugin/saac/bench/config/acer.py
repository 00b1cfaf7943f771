"""The ACER family's presets: ``acer`` (Table 4's right half on CarRacing), ``acer-minatar``
(MinAtar beside the A3C study) and ``acer-minatar-t5`` (the same with the A3C study's t_max)."""

from __future__ import annotations

from typing import Any

from saac.bench.config.a3c import (
    MINATAR_STUDY_FRAMES,
    MINATAR_STUDY_T_MAX,
    MINATAR_TEST_EPISODES,
    MINATAR_VAL_EPISODES,
    MINATAR_VAL_FRAMES,
    MINATAR_WIDTH,
    STUDY_GAMES,
)
from saac.bench.config.preset import PUBLISHED_NEG_LOG_VAR, QUICK_SCHEMES, STUDY_RUNS, Preset
from saac.defaults import ACER_DEFAULTS, PAPER_A3C

ACER_MODELS = ("ACER", "SACER", "NN-ACER")
"""The ACER family the presets compare (the paper's ACER, SACER, NoisyNet-ACER)."""
ACER_N_ENVS = 16
"""Wang et al.'s 16 actor-learner threads, as parallel envs."""
ACER_REPLAY_START = 10_000
"""Stored transitions before replay starts: the reference code's ``replay_start`` (OpenAI
baselines' ACER; it counts per env, ours all envs' transitions)."""
ACER_COMMON: dict[str, Any] = dict(
    n_envs=ACER_N_ENVS, n_steps=ACER_DEFAULTS.n_steps, learning_rate=ACER_DEFAULTS.learning_rate, lr_schedule="linear",
    gamma=ACER_DEFAULTS.gamma, ent_coef=ACER_DEFAULTS.ent_coef, max_grad_norm=ACER_DEFAULTS.max_grad_norm,
    buffer_size=ACER_DEFAULTS.buffer_size, learning_starts=ACER_REPLAY_START, replay_ratio=ACER_DEFAULTS.replay_ratio,
    replay_noise="stored",
)  # fmt: skip
"""ACER's common defaults as every ACER preset trains with them: segments of 16 envs x 20 steps,
RMSprop 7e-4 decayed linearly to 0, replay ratio 4 from 10k stored transitions, a 50k-transition
buffer, entropy 0.01, clip 10; SACER replays its stored activation noise."""

TABLE4_VALIDATION_RUNS = 10
"""Table 4's validation average over 10 runs: the ``acer`` preset's greedy episodes per validation,
whose mean counts as solved at 900."""

ACER_MINATAR_VAL_EVERY = MINATAR_VAL_FRAMES // (ACER_N_ENVS * ACER_DEFAULTS.n_steps)
"""Validation every ~100k frames (312 iterations of 16 envs x 20 steps), as the A3C study's."""
ACER_MINATAR_T5_VAL_EVERY = ACER_MINATAR_VAL_EVERY * ACER_DEFAULTS.n_steps // MINATAR_STUDY_T_MAX
"""``acer-minatar-t5``'s validation: 1248 iterations of 16 envs x 5 steps, the same 99,840 frames
as ``acer-minatar``'s, so that the two studies' curves are read at the same frames."""

ACER = Preset(
    "acer",
    summary="Table 4's right half: ACER, SACER and NN-ACER on CarRacing, its indicator bar kept",
    doc="""The ``acer`` preset: Table 4's right half, ACER, SACER and NN-ACER on ``saac/CarRacing-v0`` (the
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
    stored activation noise (``replay_noise="stored"``: exact importance weights).""",
    values=dict(
        models=list(ACER_MODELS), envs=["saac/CarRacing-v0"], env_kwargs={"cut_bar": False}, runs=3, updates=10_000,
        **ACER_COMMON, net_arch=None, head_dim=512, lstm_hidden_size=PAPER_A3C.lstm_hidden_size,
        model_policy_kwargs={m: {"lstm": True, "lstm_hidden_size": PAPER_A3C.lstm_hidden_size} for m in ACER_MODELS},
        val_every=100, val_episodes=TABLE4_VALIDATION_RUNS, test_episodes=1, solve_at=900.0,
        solve_episodes=TABLE4_VALIDATION_RUNS, stop_when_solved=True,
        schemes=list(QUICK_SCHEMES), table_scheme="vote5", variance_checkpoints=0, vote_states=0,
    ),
    sources={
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
)  # fmt: skip

ACER_MINATAR = Preset(
    "acer-minatar",
    summary="the ACER family on two MinAtar games beside the A3C study, 2M frames",
    doc="""The ``acer-minatar`` preset: the ACER family on MinAtar beside the A3C study:
    ACER, SACER (s = 4, stored-noise replay with the exact importance weights) and NN-ACER on the two
    games of ``STUDY_GAMES`` at the A3C study's 2M frames, 5 runs, MinAtar's trunk (conv + 128) and a
    shared layer of 128 (``cat[x, z]``: the A3C study's head width), feed-forward as Wang et al.'s
    Atari networks; ACER's common defaults as the ``acer`` preset (16 envs x 20 steps, RMSprop 7e-4
    decayed linearly to 0, replay ratio 4 from 10k stored transitions, a 50k-transition buffer,
    entropy 0.01, clip 10); validation every ~100k frames over 8 greedy episodes; schemes and
    tests as ``minatar-study``.""",
    values=dict(
        models=list(ACER_MODELS),
        envs=list(STUDY_GAMES),
        env_kwargs={},
        runs=STUDY_RUNS,
        frames=MINATAR_STUDY_FRAMES,
        **ACER_COMMON,
        net_arch=None,
        head_dim=MINATAR_WIDTH,
        trunk="minatar",
        neg_log_var=PUBLISHED_NEG_LOG_VAR,
        val_every=ACER_MINATAR_VAL_EVERY,
        val_episodes=MINATAR_VAL_EPISODES,
        test_episodes=MINATAR_TEST_EPISODES,
        schemes=list(QUICK_SCHEMES),
        table_scheme="vote5",
        variance_checkpoints=0,
        vote_states=0,
    ),
    sources={
        "models": "ours (the paper's ACER family: ACER, SACER, NoisyNet-ACER)",
        "envs": "ours (two MinAtar games: STUDY_GAMES, where A3C-LSTM learned within 2M frames)",
        "runs": "ours (5 runs, for power)",
        "frames": "ours (the A3C study's frames)",
        **dict.fromkeys(
            ["learning_rate", "n_steps", "gamma", "ent_coef", "max_grad_norm", "replay_ratio", "n_envs"],
            "ACER's common defaults (Wang et al. 2017; the acer preset's)",
        ),
        "lr_schedule": "reference code (OpenAI baselines' ACER: lrschedule='linear', to 0 over the budget)",
        "trunk": "MinAtar's network (Young & Tian 2019: 16 3x3 filters, a 128 layer), as the A3C study",
        "head_dim": "ours (the A3C study's head width 128)",
        "neg_log_var": "paper code (s = 4 in its published runs)",
        "replay_noise": "ours (the stored activation noise: exact importance weights)",
    },
)

ACER_MINATAR_T5 = Preset(
    "acer-minatar-t5",
    summary="acer-minatar with segments of 5 steps (the A3C study's t_max)",
    doc="""The ``acer-minatar-t5`` preset: ``acer-minatar`` with segments of 5 steps (the A3C study's t_max)
    instead of ACER's 20, four times the updates per frame (each on-policy update followed by its
    Poisson(4) replayed ones), validation at the same frames. At 20 the family barely learned Asterix
    in 2M frames (docs/results/acer_minatar_t20: test scores 0.8-3.3 against a random policy's 0.64);
    one ACER run at 5 scored 19.8 there, A3C-LSTM's level.""",
    values=dict(  # acer-minatar with the A3C study's segments, validated at the same frames
        **{k: v for k, v in ACER_MINATAR.values.items() if k not in ("n_steps", "val_every")},
        n_steps=MINATAR_STUDY_T_MAX,
        val_every=ACER_MINATAR_T5_VAL_EVERY,
    ),
    sources={
        **ACER_MINATAR.sources,
        "n_steps": "the A3C study's t_max 5 (minatar-study): at ACER's 20 (acer-minatar) the family barely learned Asterix "
        "in 2M frames (docs/results/acer_minatar_t20), one ACER run at 5 reached A3C-LSTM's score there",
        "val_every": "ours (every 99,840 frames, where acer-minatar validates)",
    },
)

ACER_PRESETS = (ACER, ACER_MINATAR, ACER_MINATAR_T5)
"""The ACER family's presets."""

__all__ = [
    "ACER",
    "ACER_COMMON",
    "ACER_MINATAR",
    "ACER_MINATAR_T5",
    "ACER_MINATAR_T5_VAL_EVERY",
    "ACER_MINATAR_VAL_EVERY",
    "ACER_MODELS",
    "ACER_N_ENVS",
    "ACER_PRESETS",
    "ACER_REPLAY_START",
    "TABLE4_VALIDATION_RUNS",
]
