DEAActuator-v0:
  n_timesteps: 3000000
  n_envs: 1024
  policy: MlpPolicy
  n_steps: 16
  batch_size: 1024
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: 0.00022130818827446075
  clip_range: 0.2
  ent_coef: 0.0
  normalize: dict(norm_obs=False, norm_reward=True)
  policy_kwargs: 'dict(net_arch={''pi'': [64, 64], ''vf'': [64, 64]}, log_std_init=-1.5)'
