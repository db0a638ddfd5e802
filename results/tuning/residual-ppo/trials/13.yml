DEAActuator-v0:
  n_timesteps: 3000000
  n_envs: 1024
  residual_scale: 0.2
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  n_steps: 32
  batch_size: 4096
  n_epochs: 3
  gamma: 0.95
  gae_lambda: 0.98
  learning_rate: 2.1033666300653418e-05
  clip_range: 0.2
  ent_coef: 0.0
  normalize: dict(norm_obs=False, norm_reward=True)
  policy_kwargs: 'dict(net_arch={''pi'': [128, 128], ''vf'': [128, 128]}, log_std_init=-1.0)'
