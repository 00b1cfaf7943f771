"""The DDPG family's presets: ``ddpg`` (Table 4's left half on BipedalWalker) and
``ddpg-explore`` (with TD3 and SA-TD3, where exploration decides)."""

from __future__ import annotations

from saac.bench.config.preset import PUBLISHED_NEG_LOG_VAR, QUICK_SCHEMES, STUDY_RUNS, Preset
from saac.defaults import LILLICRAP_DDPG

SB2_DDPG_CYCLE = 100
"""Env steps per iteration of the DDPG family's presets, each followed by as many gradient steps
(SB2's DDPG cycle)."""
GYM_SOLVE_EPISODES = 100
"""Gym's "average over 100 consecutive episodes": the greedy episodes from the validation seed
whose mean must reach an env's reward threshold for it to count as solved."""

EXPLORE_FRAMES = {"MountainCarContinuous-v0": 50_000, "LunarLanderContinuous-v3": 150_000}
"""The ``ddpg-explore`` budget per env (env steps per run)."""
EXPLORE_SOLVE_AT = {"MountainCarContinuous-v0": 90.0, "LunarLanderContinuous-v3": 200.0}
"""Each env's Gymnasium ``reward_threshold``: its "solved"."""
EXPLORE_LEARNING_STARTS = 1_000
"""Uniformly random env steps before the ``ddpg-explore`` models train (one MountainCar episode)."""

DDPG = Preset(
    "ddpg",
    summary="Table 4's left half: DDPG, SDDPG and PN-DDPG with Lillicrap et al.'s settings",
    doc="""The ``ddpg`` preset: Table 4's left half, DDPG, SDDPG and PN-DDPG on ``saac/BipedalWalker-v0``.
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
    random steps first, a greedy validation episode every 10 iterations, 10k iterations (1M frames).""",
    values=dict(
        models=["DDPG", "SDDPG", "PN-DDPG"], envs=["saac/BipedalWalker-v0"], env_kwargs={},
        runs=3, updates=10_000, n_envs=1, n_steps=SB2_DDPG_CYCLE, ddpg_defaults="lillicrap", learning_rate=LILLICRAP_DDPG.actor_learning_rate,
        critic_learning_rate=LILLICRAP_DDPG.critic_learning_rate, gamma=LILLICRAP_DDPG.gamma, tau=LILLICRAP_DDPG.tau,
        buffer_size=LILLICRAP_DDPG.buffer_size, batch_size=LILLICRAP_DDPG.batch_size, learning_starts=10_000, gradient_steps=-1,
        net_arch=list(LILLICRAP_DDPG.net_arch), neg_log_var=PUBLISHED_NEG_LOG_VAR, val_every=10, val_episodes=1, test_episodes=1,
        solve_at=300.0, solve_episodes=GYM_SOLVE_EPISODES, schemes=list(QUICK_SCHEMES), table_scheme="map", variance_checkpoints=0, vote_states=0,
        model_policy_kwargs={"SDDPG": {"final_layer_init": None}},
    ),
    sources={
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
)  # fmt: skip

DDPG_EXPLORE = Preset(
    "ddpg-explore",
    summary="the DDPG family and TD3 where exploration decides, a budget per env",
    doc="""The ``ddpg-explore`` preset: the DDPG family where exploration decides and a run fits these
    CPUs: DDPG, SDDPG (s = 4), PN-DDPG, TD3 and SA-TD3 on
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
    init, as in the ``ddpg`` preset.""",
    values=dict(
        models=["DDPG", "SDDPG", "PN-DDPG", "TD3", "SA-TD3"], envs=list(EXPLORE_FRAMES), env_kwargs={},
        runs=STUDY_RUNS, frames=max(EXPLORE_FRAMES.values()), env_frames=dict(EXPLORE_FRAMES), n_envs=1, n_steps=SB2_DDPG_CYCLE,
        ddpg_defaults="lillicrap",
        learning_rate=LILLICRAP_DDPG.actor_learning_rate, critic_learning_rate=LILLICRAP_DDPG.critic_learning_rate,
        gamma=LILLICRAP_DDPG.gamma, tau=LILLICRAP_DDPG.tau, buffer_size=LILLICRAP_DDPG.buffer_size,
        batch_size=LILLICRAP_DDPG.batch_size, learning_starts=EXPLORE_LEARNING_STARTS, gradient_steps=-1, net_arch=[64, 64],
        neg_log_var=PUBLISHED_NEG_LOG_VAR, val_every=50, val_episodes=5, test_episodes=2, env_solve_at=dict(EXPLORE_SOLVE_AT),
        solve_episodes=GYM_SOLVE_EPISODES, schemes=list(QUICK_SCHEMES), table_scheme="map", variance_checkpoints=0, vote_states=0,
        model_policy_kwargs={"SDDPG": {"final_layer_init": None}, "SA-TD3": {"final_layer_init": None}},
    ),
    sources={
        "models": "ours (the paper's DDPG family with SB3's TD3 beside it: DDPG, SDDPG, PN-DDPG, TD3, SA-TD3)",
        "envs": "ours (a sparse-reward env where exploration decides, and one that fits the CPUs)",
        "runs": "ours (5 runs, for power)",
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
)  # fmt: skip

DDPG_PRESETS = (DDPG, DDPG_EXPLORE)
"""The DDPG family's presets."""

__all__ = [
    "DDPG",
    "DDPG_EXPLORE",
    "DDPG_PRESETS",
    "EXPLORE_FRAMES",
    "EXPLORE_LEARNING_STARTS",
    "EXPLORE_SOLVE_AT",
    "GYM_SOLVE_EPISODES",
    "SB2_DDPG_CYCLE",
]
