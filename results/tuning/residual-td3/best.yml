# dea-gym tune --algo residual-td3 --trials 20 --timesteps 100000 --val-episodes 20 --eval-freq 20000 --plant twin,twin-offset,twin-creep --out results/tuning: trial 21 of 23, 4.8666 um
DEAActuator-v0:
  n_timesteps: 100000
  n_envs: 64
  residual_scale: 0.1
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  learning_rate: 7.575723516080051e-05
  buffer_size: 1000000
  batch_size: 1024
  learning_starts: 10000
  gamma: 0.98
  train_freq: 1
  gradient_steps: 16
  noise_type: normal
  noise_std: 0.2
  policy_kwargs: dict(net_arch=[128, 128])
  tau: 0.01
