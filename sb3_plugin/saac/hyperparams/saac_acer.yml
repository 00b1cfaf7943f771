# saac.ACER (policy: ACER, SACER, NN-ACER), discrete actions, rl-zoo3's format:
# python -m saac.zoo train --algo saac_acer --env <id>. Settings not given are saac.ACER's
# defaults (n_steps 20, replay ratio 4, truncation c 10, trust region delta 1, RMSprop 7e-4).
# The saac/ Atari ids are listed one by one: no AtariWrapper, no frame stacking.
CartPole-v1:
  n_envs: 8
  n_timesteps: !!float 2e5
  policy: SACER

saac/CueRecall-v0:
  n_envs: 16
  n_timesteps: !!float 5e5
  policy: SACER
  policy_kwargs: {lstm: true, lstm_hidden_size: 64, latent_dim: 64, net_arch: [64]}

saac/Seaquest-v0: &atari
  env_wrapper:
    - stable_baselines3.common.atari_wrappers.ClipRewardEnv
  n_envs: 16
  n_timesteps: !!float 1e7
  policy: SACER
  policy_kwargs: {lstm: true}
saac/Pong-v0: {<<: *atari}
saac/BeamRider-v0: {<<: *atari}
saac/Breakout-v0: {<<: *atari}
saac/Boxing-v0: {<<: *atari}
saac/Freeway-v0: {<<: *atari}
saac/MsPacman-v0: {<<: *atari}
saac/Qbert-v0: {<<: *atari}
saac/SpaceInvaders-v0: {<<: *atari}

saac/CarRacing-v0:
  n_envs: 16
  n_timesteps: !!float 5e6
  policy: SACER

# MinAtar's reference network as the trunk (a string: rl-zoo3 eval()s a string policy_kwargs
# with only torch, nn and numpy in scope).
saac/MinAtar-Breakout-v0: &minatar
  n_envs: 16
  # the envs step in saac's native vector (one call per step), seeded as rl-zoo3 seeded its DummyVecEnv
  vec_env_wrapper: saac.envs.minatar_vec.native_minatar
  n_timesteps: !!float 5e6
  policy: SACER
  policy_kwargs: "dict(features_extractor_class=__import__('saac').MinAtarTrunk, latent_dim=128)"
saac/MinAtar-Asterix-v0: {<<: *minatar}
saac/MinAtar-Freeway-v0: {<<: *minatar}
saac/MinAtar-Seaquest-v0: {<<: *minatar}
saac/MinAtar-SpaceInvaders-v0: {<<: *minatar}
