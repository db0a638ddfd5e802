DEAActuator-v0:
  n_timesteps: 3000000
  n_envs: 1024
  policy: MlpPolicy
  n_steps: 16
  batch_size: 4096
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.95
  learning_rate: 0.0008860042368182024
  clip_range: 0.3
  ent_coef: 0.0
  normalize: dict(norm_obs=False, norm_reward=True)
  policy_kwargs: 'dict(net_arch={''pi'': [64, 64], ''vf'': [64, 64]}, log_std_init=-3.0)'
