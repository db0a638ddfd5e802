DEAActuator-v0:
  n_timesteps: 100000
  n_envs: 64
  policy: MlpPolicy
  learning_rate: 0.0001804465574190525
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.95
  tau: 0.01
  train_freq: 1
  gradient_steps: 64
  ent_coef: auto
  vec_env_wrapper:
  - baselines.rl.envs.FailureCost:
      gamma: 0.98
  policy_kwargs: dict(net_arch=[128, 128])
