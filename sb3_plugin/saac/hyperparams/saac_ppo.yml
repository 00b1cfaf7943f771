# saac.PPO (noise replay: the first ratio of each update is 1) with saac's stochastic activation
# policies, rl-zoo3's format: python -m saac.zoo train --algo saac_ppo --env <id>.
# The saac/ Atari ids are listed one by one (see saac_a2c.yml): no AtariWrapper, no frame stacking.
CartPole-v1:
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: StochasticActPolicy
  n_steps: 32
  batch_size: 256
  gae_lambda: 0.8
  gamma: 0.98
  n_epochs: 20
  ent_coef: 0.0
  learning_rate: lin_0.001
  clip_range: lin_0.2
  policy_kwargs: {stochastic: half, neg_log_var: 6}

saac/Pong-v0: &atari
  env_wrapper:
    - stable_baselines3.common.atari_wrappers.ClipRewardEnv
  n_envs: 8
  n_timesteps: !!float 1e7
  policy: StochasticActPolicy
  n_steps: 128
  n_epochs: 4
  batch_size: 256
  learning_rate: lin_2.5e-4
  clip_range: lin_0.1
  vf_coef: 0.5
  ent_coef: 0.01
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
  n_steps: 256
  n_epochs: 4
  batch_size: 256
  learning_rate: lin_2.5e-4
  clip_range: 0.2
  ent_coef: 0.01
  policy_kwargs: {stochastic: half, neg_log_var: 6}

saac/BipedalWalker-v0:
  normalize: true
  n_envs: 32
  n_timesteps: !!float 5e6
  policy: StochasticActPolicy
  n_steps: 2048
  batch_size: 64
  gae_lambda: 0.95
  gamma: 0.999
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.18
  policy_kwargs: {stochastic: half, neg_log_var: 6}

# MinAtar's reference network as the trunk (a string: see saac_a2c.yml).
saac/MinAtar-Breakout-v0: &minatar
  n_envs: 16
  # the envs step in saac's native vector (one call per step), seeded as rl-zoo3 seeded its DummyVecEnv
  vec_env_wrapper: saac.envs.minatar_vec.native_minatar
  n_timesteps: !!float 5e6
  policy: StochasticActPolicy
  n_steps: 128
  n_epochs: 4
  batch_size: 256
  gamma: 0.99
  learning_rate: lin_2.5e-4
  clip_range: 0.1
  ent_coef: 0.01
  policy_kwargs: "dict(features_extractor_class=__import__('saac').MinAtarTrunk, latent_dim=128)"
saac/MinAtar-Asterix-v0: {<<: *minatar}
saac/MinAtar-Freeway-v0: {<<: *minatar}
saac/MinAtar-Seaquest-v0: {<<: *minatar}
saac/MinAtar-SpaceInvaders-v0: {<<: *minatar}
