# saac.A2C (noise replay) with saac's stochastic activation policies, rl-zoo3's format:
# python -m saac.zoo train --algo saac_a2c --env <id>. The saac/ Atari ids are listed one by one:
# saac's frames (3x80x80 float, one frame, the paper's crop and normalisation) need no AtariWrapper
# or frame stacking; rewards are clipped to their sign for training only (Monitor logs the game score).
CartPole-v1:
  n_envs: 8
  n_timesteps: !!float 5e5
  policy: StochasticActPolicy
  ent_coef: 0.0
  policy_kwargs: {stochastic: half, neg_log_var: 6}

saac/Pong-v0: &atari
  env_wrapper:
    - stable_baselines3.common.atari_wrappers.ClipRewardEnv
  n_envs: 16
  n_timesteps: !!float 1e7
  policy: StochasticActPolicy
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
  policy: StochasticActPolicy
  ent_coef: 0.01
  policy_kwargs: {stochastic: half, neg_log_var: 6}

saac/BipedalWalker-v0:
  normalize: true
  n_envs: 16
  n_timesteps: !!float 5e6
  policy: StochasticActPolicy
  ent_coef: 0.0
  max_grad_norm: 0.5
  n_steps: 8
  gae_lambda: 0.9
  vf_coef: 0.4
  gamma: 0.99
  use_rms_prop: true
  normalize_advantage: false
  learning_rate: lin_0.00096
  policy_kwargs: {stochastic: half, neg_log_var: 6}

# MinAtar's reference network as the trunk: a YAML string, because rl-zoo3 eval()s a string
# policy_kwargs with only torch, nn and numpy in scope (a mapping cannot name a class).
saac/MinAtar-Breakout-v0: &minatar
  n_envs: 16
  # the envs step in saac's native vector (one call per step), seeded as rl-zoo3 seeded its DummyVecEnv
  vec_env_wrapper: saac.envs.minatar_vec.native_minatar
  n_timesteps: !!float 5e6
  policy: StochasticActPolicy
  gamma: 0.99
  ent_coef: 0.01
  policy_kwargs: "dict(features_extractor_class=__import__('saac').MinAtarTrunk, latent_dim=128)"
saac/MinAtar-Asterix-v0: {<<: *minatar}
saac/MinAtar-Freeway-v0: {<<: *minatar}
saac/MinAtar-Seaquest-v0: {<<: *minatar}
saac/MinAtar-SpaceInvaders-v0: {<<: *minatar}
