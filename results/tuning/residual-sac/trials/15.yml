DEAActuator-v0:
  n_timesteps: 100000
  n_envs: 64
  residual_scale: 0.1
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  learning_rate: 0.000512879371845371
  buffer_size: 1000000
  batch_size: 1024
  learning_starts: 1000
  gamma: 0.99
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.05
  policy_kwargs: dict(net_arch=[128, 128])
