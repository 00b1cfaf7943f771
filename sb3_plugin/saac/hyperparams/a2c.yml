# stable-baselines3's own A2C (rl-zoo3's --algo a2c) with saac's StochasticActPolicy, imported by
# rl-zoo3 from its dotted name: python -m rl_zoo3.train --algo a2c --env saac/Seaquest-v0
# --gym-packages saac -conf <this file>. SB3's A2C samples fresh noise in its update; saac_a2c
# replays the rollout's. The saac/ Atari ids are listed one by one: no AtariWrapper, no frame stacking.
saac/Pong-v0: &atari
  env_wrapper:
    - stable_baselines3.common.atari_wrappers.ClipRewardEnv
  n_envs: 16
  n_timesteps: !!float 1e7
  policy: saac.StochasticActPolicy
  ent_coef: 0.01
  vf_coef: 0.25
  policy_kwargs: {stochastic: half, neg_log_var: 6}
saac/Seaquest-v0: {<<: *atari}
saac/BeamRider-v0: {<<: *atari}
saac/Breakout-v0: {<<: *atari}
saac/Boxing-v0: {<<: *atari}
saac/Freeway-v0: {<<: *atari}
saac/MsPacman-v0: {<<: *atari}
saac/Qbert-v0: {<<: *atari}
saac/SpaceInvaders-v0: {<<: *atari}

saac/CarRacing-v0:
  n_envs: 8
  n_timesteps: !!float 2e6
  policy: saac.StochasticActPolicy
  ent_coef: 0.01
  policy_kwargs: {stochastic: half, neg_log_var: 6}
