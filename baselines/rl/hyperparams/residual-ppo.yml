# Residual PPO: the policy's action, scaled by residual_scale, corrects the paper's feedforward.
# Batched as ppo.yml: 1024 envs x 32 steps a rollout, 0.0012 gradient steps per env step.
DEAActuator-v0:
  n_timesteps: !!float 6e6
  n_envs: 1024
  residual_scale: 0.1
  sensor_zero: tare  # the sensor's zero from 0.2 s at 0 V before each episode (baselines.rl.residual.SENSOR_ZEROS)
  sensor_offset: !!float 5e-6  # training episodes read off by up to 5 um (baselines.rl.envs.SensorOffset)
  policy: 'MlpPolicy'
  n_steps: 32
  batch_size: 4096
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  normalize: "dict(norm_obs=False, norm_reward=True)"
  policy_kwargs: "dict(log_std_init=-1.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
