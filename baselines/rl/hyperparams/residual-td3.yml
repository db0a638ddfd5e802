# Residual TD3: the policy's action, scaled by residual_scale, corrects the paper's feedforward.
# rl-zoo3 format (hyperparams/<algo>.yml, one entry per env id); residual_scale is dea-gym's key.
# Batched as sac.yml: 64 envs, 4 gradient steps of 512 per step of all of them (1/16 per env step).
DEAActuator-v0:
  n_timesteps: !!float 2e5
  n_envs: 64
  residual_scale: 0.1
  sensor_zero: tare  # the sensor's zero from 0.2 s at 0 V before each episode (baselines.rl.residual.SENSOR_ZEROS)
  sensor_offset: !!float 5e-6  # training episodes read off by up to 5 um (baselines.rl.envs.SensorOffset)
  policy: 'MlpPolicy'
  learning_rate: 'lin_1e-3'
  buffer_size: 1000000
  batch_size: 512
  learning_starts: 10000
  gamma: 0.98
  train_freq: 1
  gradient_steps: 4
  noise_type: 'normal'
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[64, 64])"
