# saac.RecurrentA2C, the paper's A3C-LSTM family (policy: A3C-LSTM, SA3C, FSA3C, HPA3C, NN-A3C),
# rl-zoo3's format: python -m saac.zoo train --algo recurrent_a2c --env <id>. Settings not given
# are the paper code's (saac.PAPER_A3C: t_max 20, Adam 5e-4 eps 1e-3, gamma 0.95, loss
# (policy + 5 value) / T, clip 40). The saac/ Atari ids are listed one by one: one 3x80x80 frame
# into the LSTM, as the paper, no AtariWrapper or frame stacking.
saac/CueRecall-v0:
  n_envs: 16
  n_timesteps: !!float 5e5
  policy: SA3C
  learning_rate: !!float 2e-3
  policy_kwargs: {lstm_hidden_size: 64, head_dim: 64, net_arch: [64]}

CartPole-v1:
  n_envs: 8
  n_timesteps: !!float 2e5
  policy: SA3C
  gamma: 0.99
  learning_rate: !!float 1e-3
  policy_kwargs: {lstm_hidden_size: 64, head_dim: 64, net_arch: [64]}

saac/Seaquest-v0: &atari
  n_envs: 16
  n_timesteps: !!float 1e7
  policy: SA3C
  clip_reward: 1.0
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
  policy: SA3C

# The bench's minatar preset: MinAtar's reference network as the trunk (a string: rl-zoo3
# eval()s a string policy_kwargs with only torch, nn and numpy in scope), LSTM and heads 128.
saac/MinAtar-Breakout-v0: &minatar
  n_envs: 16
  # the envs step in saac's native vector (one call per step), seeded as rl-zoo3 seeded its DummyVecEnv
  vec_env_wrapper: saac.envs.minatar_vec.native_minatar
  n_timesteps: !!float 5e6
  policy: SA3C
  n_steps: 5
  learning_rate: !!float 1e-3
  gamma: 0.99
  policy_kwargs: "dict(features_extractor_class=__import__('saac').MinAtarTrunk, lstm_hidden_size=128, head_dim=128)"
saac/MinAtar-Asterix-v0: {<<: *minatar}
saac/MinAtar-Freeway-v0: {<<: *minatar}
saac/MinAtar-Seaquest-v0: {<<: *minatar}
saac/MinAtar-SpaceInvaders-v0: {<<: *minatar}
