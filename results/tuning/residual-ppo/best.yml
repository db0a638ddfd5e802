# dea-gym tune --algo residual-ppo --trials 20 --timesteps 3000000 --val-episodes 20 --eval-freq 500000 --plant twin,twin-offset,twin-creep --out results/tuning: trial 10 of 23, 1.8610 um
DEAActuator-v0:
  n_timesteps: 3000000
  n_envs: 1024
  residual_scale: 0.2
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  n_steps: 32
  batch_size: 1024
  n_epochs: 3
  gamma: 0.95
  gae_lambda: 0.98
  learning_rate: 0.000527150760806277
  clip_range: 0.1
  ent_coef: 0.0
  normalize: dict(norm_obs=False, norm_reward=True)
  policy_kwargs: 'dict(net_arch={''pi'': [128, 128], ''vf'': [128, 128]}, log_std_init=-2.0)'
