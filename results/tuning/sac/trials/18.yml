DEAActuator-v0:
  n_timesteps: 100000
  n_envs: 64
  policy: MlpPolicy
  learning_rate: 0.00037701727753359707
  buffer_size: 1000000
  batch_size: 1024
  learning_starts: 10000
  gamma: 0.98
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  vec_env_wrapper:
  - baselines.rl.envs.FailureCost:
      gamma: 0.98
  policy_kwargs: dict(net_arch=[128, 128])
