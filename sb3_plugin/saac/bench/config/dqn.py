"""The DQN family's presets: ``dqn`` (DQN, SA-DQN, NN-DQN and two exploration controls on two
MinAtar games with MinAtar's DQN) and ``dqn-minatar5`` (the comparison on all five games, past
the schedule, with Revisiting Rainbow's DQN)."""

from __future__ import annotations

from saac.bench.config.a3c import MINATAR_TEST_EPISODES, MINATAR_VAL_EPISODES, MINATAR_VAL_FRAMES
from saac.bench.config.preset import PUBLISHED_NEG_LOG_VAR, QUICK_SCHEMES, STUDY_RUNS, Preset
from saac.defaults import MINATAR_DQN, REVISITING_RAINBOW_DQN

DQN = Preset(
    "dqn",
    summary="DQN, SA-DQN, NN-DQN and two exploration controls on two MinAtar games, MinAtar's DQN",
    doc="""The ``dqn`` preset: DQN (epsilon-greedy), SA-DQN (s = 4) and NN-DQN (NoisyNet-DQN) on MinAtar's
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
    differs from the greedy one (``greedy_disagreement``).""",
    values=dict(
        models=["DQN", "SA-DQN", "NN-DQN", "Greedy-DQN", "Eps10k-DQN"], envs=["saac/MinAtar-Breakout-v0", "saac/MinAtar-SpaceInvaders-v0"],
        env_kwargs={},
        runs=STUDY_RUNS, frames=MINATAR_DQN.frames, n_envs=1, n_steps=MINATAR_DQN.train_freq, gradient_steps=MINATAR_DQN.gradient_steps,
        dqn_defaults="minatar", learning_rate=MINATAR_DQN.learning_rate, gamma=MINATAR_DQN.gamma,
        buffer_size=MINATAR_DQN.buffer_size, batch_size=MINATAR_DQN.batch_size, learning_starts=MINATAR_DQN.learning_starts,
        trunk="minatar_conv", net_arch=[MINATAR_DQN.hidden], neg_log_var=PUBLISHED_NEG_LOG_VAR,
        val_every=MINATAR_VAL_FRAMES // MINATAR_DQN.train_freq,  # an iteration: one env x train_freq frames
        val_episodes=MINATAR_VAL_EPISODES, test_episodes=MINATAR_TEST_EPISODES, schemes=list(QUICK_SCHEMES), table_scheme="map",
    ),
    sources={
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
)  # fmt: skip

FIVE_GAMES_RUNS = 3
"""Runs per model and game of ``dqn-minatar5``: 3, not 5, so that 4 models x 5 games fit about 12
hours of a 2-core machine at 1M frames (the measured cost is in docs/results/minatar_dqn5/README.md)."""

DQN_MINATAR5 = Preset(
    "dqn-minatar5",
    summary="DQN, the greedy control, SA-DQN and NN-DQN on MinAtar's five games, 1M frames, Revisiting Rainbow's DQN",
    doc="""The ``dqn-minatar5`` preset: whether SA-DQN's lead over epsilon-greedy DQN is its noise's
    (it beats the greedy control, Greedy-DQN) or the schedule's, on all five MinAtar games, past the
    schedule: DQN, Greedy-DQN, SA-DQN (s = 4) and NN-DQN, 1M frames each (four times the epsilon
    schedule). One update every 4 frames, as Revisiting Rainbow's MinAtar DQN (Obando-Ceron & Castro
    2021; ``dqn_defaults="revisiting_rainbow"``: Adam lr 2.5e-4, eps 3.125e-4, the target copied every
    1000 frames, 1000 random frames first, DQN's epsilon 1 -> 0.01 over the next 250k), so that the
    study fits the machine; MinAtar's network (a 16-filter conv and a 128 layer, the SA layer of
    SA-DQN) for every model, where Revisiting Rainbow's DQN has no hidden layer.""",
    values=dict(
        models=["DQN", "Greedy-DQN", "SA-DQN", "NN-DQN"],
        envs=[f"saac/MinAtar-{g}-v0" for g in ("Asterix", "Breakout", "Freeway", "Seaquest", "SpaceInvaders")], env_kwargs={},
        runs=FIVE_GAMES_RUNS, frames=1_000_000, n_envs=1, n_steps=REVISITING_RAINBOW_DQN.train_freq,
        gradient_steps=REVISITING_RAINBOW_DQN.gradient_steps, dqn_defaults="revisiting_rainbow",
        learning_rate=REVISITING_RAINBOW_DQN.learning_rate, gamma=REVISITING_RAINBOW_DQN.gamma,
        buffer_size=REVISITING_RAINBOW_DQN.buffer_size, batch_size=REVISITING_RAINBOW_DQN.batch_size,
        learning_starts=REVISITING_RAINBOW_DQN.learning_starts, trunk="minatar_conv", net_arch=[MINATAR_DQN.hidden],
        neg_log_var=PUBLISHED_NEG_LOG_VAR, val_every=50_000 // REVISITING_RAINBOW_DQN.train_freq,
        val_episodes=MINATAR_VAL_EPISODES, test_episodes=MINATAR_TEST_EPISODES, schemes=list(QUICK_SCHEMES), table_scheme="map",
        env_table_scheme={"saac/MinAtar-Freeway-v0": "sample"},
    ),
    sources={
        "models": "ours: DQN (epsilon-greedy), the greedy control (no epsilon after the random frames, no noise), SA-DQN "
        "and NoisyNet-DQN (Fortunato et al. 2018), the dqn preset's comparison past its schedule",
        "envs": "MinAtar (Young & Tian 2019: the five games)",
        "env_kwargs": "saac's ids: MinAtar's sticky actions 0.1 and difficulty ramping, each game's minimal action set",
        "runs": "ours: 3 runs, so that 4 models x 5 games at 1M frames fit about 12 hours of a 2-core machine (5 do not)",
        "frames": "ours: 1M frames, four times DQN's epsilon schedule (Revisiting Rainbow trained 10M)",
        "n_envs": "Revisiting Rainbow (Dopamine: one env)",
        "n_steps": "Revisiting Rainbow (Configs/dqn_<game>.gin: update_period 4, an update every 4 frames)",
        "gradient_steps": "Revisiting Rainbow (Dopamine's DQN: one minibatch per update)",
        "learning_rate": "Revisiting Rainbow (Configs/dqn_<game>.gin: create_optimizer.learning_rate 2.5e-4)",
        "gamma": "Revisiting Rainbow (Configs/dqn_<game>.gin: gamma 0.99)",
        "buffer_size": "Revisiting Rainbow (Configs/dqn_<game>.gin: replay_capacity 100k)",
        "batch_size": "Revisiting Rainbow (Configs/dqn_<game>.gin: batch_size 32)",
        "learning_starts": "Revisiting Rainbow (Configs/dqn_<game>.gin: min_replay_history 1000)",
        "dqn_defaults": "Revisiting Rainbow (Configs/dqn_<game>.gin: Adam, eps 3.125e-4, target_update_period 1000, the "
        "Huber loss; Dopamine JaxDQNAgent's defaults: epsilon_train 0.01, epsilon_decay_period 250k); no gradient clipping",
        "trunk": "MinAtar (examples/dqn.py: one 16-filter 3x3 conv, stride 1; Revisiting Rainbow's: the same filters)",
        "net_arch": "MinAtar (examples/dqn.py: one 128-unit hidden layer, SA-DQN's SA layer; Revisiting Rainbow's DQN has none)",
        "neg_log_var": "paper code (s = 4 in its published runs)",
        "val_every": "ours: validation every 50k frames (12500 iterations of 4 frames)",
        "schemes": "paper text (Table 3: MAP, one sample, vote over 5; vote over 50 left out for time)",
        "table_scheme": "ours: the greedy MAP policy (mean weights for NN-DQN)",
        "env_table_scheme": "paper text (Table 2: one sample on Freeway, where MAP stands still)",
        "tau": "unused by the DQN family (the target network is copied every 1000 frames: dqn_defaults)",
        "max_grad_norm": "unused by the DQN family (dqn_defaults: no gradient clipping)",
    },
)  # fmt: skip

DQN_PRESETS = (DQN, DQN_MINATAR5)
"""The DQN family's presets."""

__all__ = ["DQN", "DQN_MINATAR5", "DQN_PRESETS", "FIVE_GAMES_RUNS"]
