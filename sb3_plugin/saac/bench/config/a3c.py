"""The A3C family's presets: ``short`` and ``demo`` (a memory task, the MLP trunk), ``paper``
(the paper's Atari settings), ``paper-code`` (``paper`` as the paper's public code ran it), ``minatar`` and ``minatar-study`` (MinAtar with MinAtar's trunk),
and the constants of the MinAtar studies the other families share."""

from __future__ import annotations

from saac.bench.config.preset import PUBLISHED_NEG_LOG_VAR, QUICK_SCHEMES, STUDY_RUNS, Preset
from saac.defaults import MINATAR_DQN, PAPER_A3C
from saac.envs.minatar import env_ids

MINATAR_IDS = env_ids()
"""The five MinAtar games' ids (``saac/MinAtar-<Game>-v0``)."""
MINATAR_WIDTH = MINATAR_DQN.hidden
"""The width of MinAtar's network's hidden layer (128), which the LSTM and the heads of the
MinAtar presets match."""
MINATAR_VAL_FRAMES = 100_000
"""Frames between two validations in the MinAtar studies (~100k; rounded down to whole iterations)."""
MINATAR_VAL_EPISODES, MINATAR_TEST_EPISODES = 8, 5
"""Greedy episodes per validation and episodes per test seed in the MinAtar studies."""
MINATAR_STUDY_ENVS, MINATAR_STUDY_T_MAX, MINATAR_STUDY_LR = 16, 5, 1e-3
"""The batch of the ``minatar`` and ``minatar-study`` presets: 16 native envs x t_max 5 at lr
1e-3 (the ``minatar`` preset's sweep, in its doc); the batch sweep (docs/results/minatar_batch) found 64 envs learning less per frame and, at 2-2.5x
the frames/s, less per second too."""
MINATAR_STUDY_VAL_EVERY = MINATAR_VAL_FRAMES // (MINATAR_STUDY_ENVS * MINATAR_STUDY_T_MAX)
"""Validation every ~100k frames."""
MINATAR_STUDY_FRAMES = 2_000_000
"""Frames per run of the MinAtar studies (at least 2M)."""
STUDY_GAMES = ("saac/MinAtar-Breakout-v0", "saac/MinAtar-Asterix-v0")
"""The two MinAtar games the noise sweep and the ACER family run on: those where the A3C-LSTM
check (docs/results/minatar_s4_2m) learned clearly within 2M frames (test 21.1 and 25.0 against
a random policy's 0.29 and 0.41), and the first the A3C study runs."""

_PAPER_CODE = "paper code (its public A3C-LSTM code)"
_OURS = "ours (the paper is silent)"

SHORT = Preset(
    "short",
    summary="a short protocol on a memory task with the MLP trunk (the defaults)",
    doc="""The defaults (``ProtocolConfig``'s): a short protocol on a memory task with the MLP trunk.""",
    values={},
)

DEMO = Preset(
    "demo",
    summary="short with 2 runs per model (what `demo` runs, then reports)",
    doc="""The ``short`` protocol with 2 runs per model (``python -m saac.bench demo``).""",
    values=dict(runs=2),
)

PAPER = Preset(
    "paper",
    summary="the paper's Atari settings: 64 envs x 20 steps, 150k updates, LSTM 512",
    doc="""The paper's Atari settings (64 envs x 20 steps, 150k updates, LSTM 512), from its public
    A3C-LSTM code (``saac.defaults.paper_a3c``), on one of Table 2's games.""",
    values=dict(
        models=["A3C-LSTM", "SA3C", "FSA3C", "HPA3C", "NN-A3C"], envs=["saac/Seaquest-v0"], env_kwargs={},
        runs=3, updates=PAPER_A3C.updates, n_envs=PAPER_A3C.n_envs, n_steps=PAPER_A3C.n_steps,
        learning_rate=PAPER_A3C.learning_rate, gamma=PAPER_A3C.gamma, gae_lambda=PAPER_A3C.gae_lambda,
        ent_coef=PAPER_A3C.ent_coef, vf_coef=PAPER_A3C.vf_coef, max_grad_norm=PAPER_A3C.max_grad_norm,
        clip_reward=PAPER_A3C.clip_reward, lstm_hidden_size=PAPER_A3C.lstm_hidden_size, head_dim=PAPER_A3C.head_dim,
        net_arch=None, val_every=PAPER_A3C.val_every, val_episodes=1, test_episodes=1,
        neg_log_var=PUBLISHED_NEG_LOG_VAR, model_policy_kwargs={"HPA3C": {"crelu": True}}, env_table_scheme={"saac/Freeway-v0": "sample"},
        env_trunk={},
    ),
    sources={
        "models": "paper text (section 5: A3C-LSTM, SA3C, FSA3C, HPA3C, NoisyNet-A3C)",
        "envs": "ours (one of Table 2's games; give the others with --envs)",
        "env_kwargs": "paper text (section 5.1: frame skip 2-4, cropped, 80x80: saac/<Game>-v0's defaults)",
        "runs": "paper text (section 5.2, step 1: 3 runs)",
        **dict.fromkeys(
            ["updates", "n_envs", "n_steps", "learning_rate", "gamma", "gae_lambda", "ent_coef", "vf_coef", "max_grad_norm",
             "clip_reward", "lstm_hidden_size", "head_dim", "val_every"],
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
)  # fmt: skip

PAPER_CODE_HPA3C_NEG_LOG_VAR = 6.0
"""HPA3C's prior s in the paper code's runs: its README's HPA3C command sets no ``--sig``, so the
prior kept the code's default s = 6 (the other commands set 4)."""
PAPER_CODE_PROB_CLAMP = 1e-6
"""The paper code's clamp of the action probabilities before the log and the entropy."""

PAPER_CODE = Preset(
    "paper-code",
    summary="the paper preset as the authors' public code ran it (less its two aliasing bugs)",
    doc="""The ``paper`` preset run as the paper's public A3C-LSTM code ran it, less its two aliasing
    bugs (the bootstrap value that aliases the running return, the saved advantages that alias
    each other; docs/paper-code.md): the LSTM keeps torch's init, the update clamps the
    probabilities to [1e-6, 1 - 1e-6], an episode that ends mid-rollout is divided by its own
    step count, validation and test act greedily on one sampled activation, HPA3C's prior has
    s = 6, and FSA3C is left out (their ``--model_type fsa3c`` built the SA3C model, so the
    paper's FSA3C runs were SA3C runs: SA3C's runs stand for them).""",
    values=dict(
        PAPER.values,
        models=["A3C-LSTM", "SA3C", "HPA3C", "NN-A3C"], lstm_init="torch", prob_clamp=PAPER_CODE_PROB_CLAMP,
        loss_norm="episode", val_scheme="sample", table_scheme="sample",
        model_policy_kwargs={"HPA3C": {"crelu": True, "neg_log_var": PAPER_CODE_HPA3C_NEG_LOG_VAR}},
    ),
    sources={
        **PAPER.sources,
        "models": "paper code (main_atari.py: --model_type fsa3c builds the SA3C model, so FSA3C's runs were SA3C's; "
        "the others as the paper's section 5)",
        "lstm_init": "paper code (its init_weights never matches LSTMCell: torch's own init)",
        "prob_clamp": "paper code (the agent clamps the probabilities to [1e-6, 1 - 1e-6] for the log and the entropy)",
        "loss_norm": "paper code (an env whose episode ends stops for the rollout; its loss is divided by its own step count)",
        "val_scheme": "paper code (validation acts greedily on one sampled activation: the model stays stochastic)",
        "table_scheme": "paper code (its test acts greedily on one sampled activation; the paper text's Table 2: vote over 5)",
        "model_policy_kwargs": "paper text (section 5.2: HPA3C with concatenated ReLU); paper code (the README's HPA3C "
        "command sets no --sig: the prior's s = 6)",
        "neg_log_var": "paper code (s = 4 in its published SA3C runs): SA3C's; HPA3C's prior s = 6 (model_policy_kwargs)",
    },
)  # fmt: skip

MINATAR = Preset(
    "minatar",
    summary="the A3C family on three MinAtar games with MinAtar's trunk, 5M frames",
    doc="""The ``minatar`` preset: the A3C family on three MinAtar games (``saac/MinAtar-<Game>-v0``) with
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
    4.03 +- 0.31. Validation every 1250 updates is every 100k frames.""",
    values=dict(
        models=["A3C-LSTM", "SA3C", "NN-A3C"], envs=["saac/MinAtar-Breakout-v0", "saac/MinAtar-Freeway-v0", "saac/MinAtar-SpaceInvaders-v0"],
        env_kwargs={}, runs=3, frames=MINATAR_DQN.frames, n_envs=MINATAR_STUDY_ENVS, n_steps=MINATAR_STUDY_T_MAX,
        learning_rate=MINATAR_STUDY_LR, gamma=MINATAR_DQN.gamma, lstm_hidden_size=MINATAR_WIDTH, head_dim=MINATAR_WIDTH,
        net_arch=None, trunk="minatar", val_every=MINATAR_STUDY_VAL_EVERY, val_episodes=MINATAR_VAL_EPISODES,
        test_episodes=MINATAR_TEST_EPISODES,
    ),
    sources={
        "envs": "MinAtar (Young & Tian 2019): three of its five games",
        "trunk": "MinAtar's network (16 3x3 filters, a 128 layer)",
        "lstm_hidden_size": "ours (128, to match MinAtar's network)",
        "head_dim": "ours (128, to match MinAtar's network)",
        "gamma": "MinAtar (0.99)",
        "frames": "MinAtar (5M frames)",
        "learning_rate": "ours (a sweep of A3C-LSTM on Breakout, see PRESETS' docstring)",
        "n_steps": "ours (a sweep of A3C-LSTM on Breakout, see PRESETS' docstring)",
    },
)  # fmt: skip

MINATAR_STUDY = Preset(
    "minatar-study",
    summary="the A3C family on MinAtar's five games at s = 4, 2M frames, 5 runs",
    doc="""The A3C family on MinAtar's five games at the paper's s = 4: the ``minatar`` preset's batch
    (``MINATAR_STUDY_ENVS``: 16 native envs x t_max 5 at lr 1e-3), ``MINATAR_STUDY_FRAMES`` (2M)
    frames per run, 5 runs, validation every ~100k frames.""",
    values=dict(
        models=["A3C-LSTM", "SA3C", "FSA3C", "HPA3C", "NN-A3C"], envs=MINATAR_IDS, env_kwargs={}, runs=STUDY_RUNS,
        frames=MINATAR_STUDY_FRAMES, n_envs=MINATAR_STUDY_ENVS, n_steps=MINATAR_STUDY_T_MAX, learning_rate=MINATAR_STUDY_LR,
        gamma=MINATAR_DQN.gamma, lstm_hidden_size=MINATAR_WIDTH, head_dim=MINATAR_WIDTH, net_arch=None, trunk="minatar",
        neg_log_var=PUBLISHED_NEG_LOG_VAR,
        model_policy_kwargs={"HPA3C": {"crelu": True}}, env_table_scheme={"saac/MinAtar-Freeway-v0": "sample"},
        val_every=MINATAR_STUDY_VAL_EVERY, val_episodes=MINATAR_VAL_EPISODES, test_episodes=MINATAR_TEST_EPISODES,
        schemes=list(QUICK_SCHEMES),
    ),
    sources={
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
)  # fmt: skip

A3C_PRESETS = (SHORT, DEMO, PAPER, PAPER_CODE, MINATAR, MINATAR_STUDY)
"""The A3C family's presets."""

__all__ = [
    "A3C_PRESETS",
    "DEMO",
    "MINATAR",
    "MINATAR_IDS",
    "MINATAR_STUDY",
    "MINATAR_STUDY_ENVS",
    "MINATAR_STUDY_FRAMES",
    "MINATAR_STUDY_LR",
    "MINATAR_STUDY_T_MAX",
    "MINATAR_STUDY_VAL_EVERY",
    "MINATAR_TEST_EPISODES",
    "MINATAR_VAL_EPISODES",
    "MINATAR_VAL_FRAMES",
    "MINATAR_WIDTH",
    "PAPER",
    "PAPER_CODE",
    "PAPER_CODE_HPA3C_NEG_LOG_VAR",
    "PAPER_CODE_PROB_CLAMP",
    "SHORT",
    "STUDY_GAMES",
]
