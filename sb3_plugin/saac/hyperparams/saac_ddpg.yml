# saac.DDPG (policy: SDDPG, PN-DDPG, DDPG), rl-zoo3's format: python -m saac.zoo train --algo saac_ddpg --env <id>.
# SDDPG and PN-DDPG explore by themselves: give no noise_type (DDPG's default is OU noise, sigma 0.2).
# BipedalWalker follows the bench's ddpg preset (100 env steps, then as many gradient steps).
Pendulum-v1:
  n_timesteps: 20000
  policy: SDDPG
  gamma: 0.98
  buffer_size: 200000
  learning_starts: 10000
  gradient_steps: 1
  train_freq: 1
  learning_rate: !!float 1e-3
  policy_kwargs: {net_arch: [400, 300]}

saac/BipedalWalker-v0:
  n_timesteps: !!float 1e6
  policy: SDDPG
  gamma: 0.99
  tau: 0.005
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  train_freq: 100
  gradient_steps: -1
  learning_rate: !!float 1e-3
  policy_kwargs: {net_arch: [400, 300], neg_log_var: 4}
