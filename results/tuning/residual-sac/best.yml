# dea-gym tune --algo residual-sac --trials 20 --timesteps 100000 --val-episodes 20 --eval-freq 20000 --plant twin,twin-offset,twin-creep --out results/tuning: trial 18 of 21, 4.1220 um
DEAActuator-v0:
  n_timesteps: 100000
  n_envs: 64
  residual_scale: 0.05
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  learning_rate: 0.0003793365943321285
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 16
  ent_coef: auto_0.05
  policy_kwargs: dict(net_arch=[128, 128])
