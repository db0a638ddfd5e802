# TD3 from scratch: the policy's action is the (scaled) voltage. rl-zoo3 format.
DEAActuator-v0:
  n_timesteps: !!float 2e5
  n_envs: 1
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 3000
  gamma: 0.98
  train_freq: 4
  gradient_steps: 2
  noise_type: 'normal'
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[64, 64])"
