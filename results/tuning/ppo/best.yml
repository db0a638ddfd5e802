# dea-gym tune --algo ppo --trials 20 --timesteps 3000000 --val-episodes 20 --eval-freq 500000 --plant twin --out results/tuning: trial 12 of 21, 4.9232 um
DEAActuator-v0:
  n_timesteps: 3000000
  n_envs: 1024
  policy: MlpPolicy
  n_steps: 16
  batch_size: 4096
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: 0.0005914632643277764
  clip_range: 0.3
  ent_coef: 0.0
  normalize: dict(norm_obs=False, norm_reward=True)
  policy_kwargs: 'dict(net_arch={''pi'': [256, 256], ''vf'': [256, 256]}, log_std_init=-1.5)'
