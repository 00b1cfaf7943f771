# saac.TD3 (policy: SA-TD3, PN-TD3, TD3), rl-zoo3's format: python -m saac.zoo train --algo saac_td3 --env <id>.
# SA-TD3 and PN-TD3 explore by themselves: give no noise_type (TD3's default is Gaussian, std 0.1).
Pendulum-v1:
  n_timesteps: 20000
  policy: SA-TD3
  gamma: 0.98
  buffer_size: 200000
  learning_starts: 10000
  gradient_steps: 1
  train_freq: 1
  learning_rate: !!float 1e-3
  policy_kwargs: {net_arch: [400, 300]}

saac/BipedalWalker-v0:
  n_timesteps: !!float 1e6
  policy: SA-TD3
  gamma: 0.99
  tau: 0.005
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  train_freq: 100
  gradient_steps: -1
  learning_rate: !!float 1e-3
  policy_kwargs: {net_arch: [400, 300], neg_log_var: 4}
