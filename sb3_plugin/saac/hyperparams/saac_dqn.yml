# saac.DQN (policy: SA-DQN, NN-DQN, DQN), rl-zoo3's format: python -m saac.zoo train --algo saac_dqn --env <id>.
# SA-DQN and NN-DQN explore through their noise alone (epsilon 0): give them no exploration_* setting
# (saac.DQN refuses them unless epsilon_greedy: true). CartPole: rl-zoo3's DQN settings with a quarter
# of its gradient steps on a [64, 64] net, as tests/dqn/test_dqn_learning.py trains it (solved at seed 0
# within 50k steps), and the SA layer's default s = 6.
CartPole-v1:
  n_timesteps: !!float 5e4
  policy: SA-DQN
  learning_rate: !!float 2.3e-3
  batch_size: 64
  buffer_size: 100000
  learning_starts: 1000
  gamma: 0.99
  target_update_interval: 10
  train_freq: 256
  gradient_steps: 64
  policy_kwargs: {net_arch: [64, 64], neg_log_var: 6}

# MinAtar's DQN (defaults: minatar: centered RMSprop lr 2.5e-4, replay 100k, batch 32, an update per
# frame, the target copied every 1000 frames, 5000 random frames first) and its network (the policy's
# default for MinAtar frames: a 16-filter 3x3 conv, then the 128 layer as the SA layer); s = 4.
saac/MinAtar-Breakout-v0: &minatar
  n_envs: 1
  # the env steps in saac's native vector, seeded as rl-zoo3 seeded its DummyVecEnv
  vec_env_wrapper: saac.envs.minatar_vec.native_minatar
  n_timesteps: !!float 5e6
  policy: SA-DQN
  defaults: minatar
  policy_kwargs: {neg_log_var: 4}
saac/MinAtar-Asterix-v0: {<<: *minatar}
saac/MinAtar-Freeway-v0: {<<: *minatar}
saac/MinAtar-Seaquest-v0: {<<: *minatar}
saac/MinAtar-SpaceInvaders-v0: {<<: *minatar}
