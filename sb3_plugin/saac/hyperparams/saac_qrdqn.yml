# saac.QRDQN (policy: SA-QRDQN, NN-QRDQN, QRDQN), rl-zoo3's format: python -m saac.zoo train --algo saac_qrdqn --env <id>.
# The noise variants explore through their noise alone (epsilon 0): give them no exploration_* setting.
# CartPole: rl-zoo3's QR-DQN settings (10 quantiles) with a quarter of its gradient steps on a [64, 64] net.
CartPole-v1:
  n_timesteps: !!float 5e4
  policy: SA-QRDQN
  learning_rate: !!float 2.3e-3
  batch_size: 64
  buffer_size: 100000
  learning_starts: 1000
  gamma: 0.99
  target_update_interval: 10
  train_freq: 256
  gradient_steps: 64
  policy_kwargs: {net_arch: [64, 64], n_quantiles: 10, neg_log_var: 6}

# MinAtar's DQN settings (defaults: minatar; MinAtar ships no QR-DQN) and network, 50 quantiles.
saac/MinAtar-Breakout-v0: &minatar
  n_envs: 1
  vec_env_wrapper: saac.envs.minatar_vec.native_minatar
  n_timesteps: !!float 5e6
  policy: SA-QRDQN
  defaults: minatar
  policy_kwargs: {neg_log_var: 4, n_quantiles: 50}
saac/MinAtar-Asterix-v0: {<<: *minatar}
saac/MinAtar-Freeway-v0: {<<: *minatar}
saac/MinAtar-Seaquest-v0: {<<: *minatar}
saac/MinAtar-SpaceInvaders-v0: {<<: *minatar}
