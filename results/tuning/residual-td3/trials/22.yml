DEAActuator-v0:
  n_timesteps: 100000
  n_envs: 64
  residual_scale: 0.05
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  learning_rate: 3.6702417068255435e-05
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.98
  train_freq: 1
  gradient_steps: 64
  noise_type: normal
  noise_std: 0.05
  policy_kwargs: dict(net_arch=[64, 64])
  tau: 0.02
