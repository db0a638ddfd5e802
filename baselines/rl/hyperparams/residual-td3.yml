# Residual TD3: the policy's action, scaled by residual_scale, corrects the paper's feedforward.
# rl-zoo3 format (hyperparams/<algo>.yml, one entry per env id); residual_scale is dea-gym's key.
DEAActuator-v0:
  n_timesteps: !!float 3e5
  n_envs: 1
  residual_scale: 0.1
  policy: 'MlpPolicy'
  learning_rate: 'lin_1e-3'
  buffer_size: 300000
  batch_size: 256
  learning_starts: 3000
  gamma: 0.98
  train_freq: 4
  gradient_steps: 2
  noise_type: 'normal'
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[64, 64])"
