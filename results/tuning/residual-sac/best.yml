# dea-gym tune --algo residual-sac --trials 20 --timesteps 100000 --val-episodes 20 --eval-freq 20000 --plant twin,twin-offset,twin-creep --out results/tuning: trial 3 of 5, 5.6897 um
DEAActuator-v0:
  n_timesteps: 100000
  n_envs: 64
  residual_scale: 0.1
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  learning_rate: 0.00022341434712249195
  buffer_size: 1000000
  batch_size: 512
  learning_starts: 10000
  gamma: 0.95
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.05
  policy_kwargs: dict(net_arch=[64, 64])
