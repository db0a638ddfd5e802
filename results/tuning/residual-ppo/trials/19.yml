DEAActuator-v0:
  n_timesteps: 3000000
  n_envs: 1024
  residual_scale: 0.1
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  n_steps: 16
  batch_size: 4096
  n_epochs: 3
  gamma: 0.99
  gae_lambda: 0.9
  learning_rate: 0.00017900691544000784
  clip_range: 0.1
  ent_coef: 0.0
  normalize: dict(norm_obs=False, norm_reward=True)
  policy_kwargs: 'dict(net_arch={''pi'': [256, 256], ''vf'': [256, 256]}, log_std_init=-2.0)'
