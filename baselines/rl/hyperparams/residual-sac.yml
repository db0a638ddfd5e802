# Residual SAC: the policy's action, scaled by residual_scale, corrects the paper's feedforward.
# rl-zoo3 format (hyperparams/<algo>.yml, one entry per env id); residual_scale is dea-gym's key.
DEAActuator-v0:
  n_timesteps: !!float 3e5
  n_envs: 1
  residual_scale: 0.05
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 3000
  gamma: 0.98
  tau: 0.01
  train_freq: 4
  gradient_steps: 2
  ent_coef: 'auto_0.05'
  policy_kwargs: "dict(net_arch=[64, 64])"
