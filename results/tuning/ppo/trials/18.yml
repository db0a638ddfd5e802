DEAActuator-v0:
  n_timesteps: 3000000
  n_envs: 1024
  policy: MlpPolicy
  n_steps: 16
  batch_size: 16384
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.9
  learning_rate: 0.0009791405188210053
  clip_range: 0.3
  ent_coef: 0.0
  normalize: dict(norm_obs=False, norm_reward=True)
  policy_kwargs: 'dict(net_arch={''pi'': [128, 128], ''vf'': [128, 128]}, log_std_init=-2.0)'
