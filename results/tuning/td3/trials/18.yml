DEAActuator-v0:
  n_timesteps: 100000
  n_envs: 64
  policy: MlpPolicy
  learning_rate: 0.0001399845081953712
  buffer_size: 1000000
  batch_size: 512
  learning_starts: 1000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 16
  noise_type: normal
  noise_std: 0.3
  vec_env_wrapper:
  - baselines.rl.envs.FailureCost:
      gamma: 0.98
  policy_kwargs: dict(net_arch=[64, 64])
  tau: 0.005
