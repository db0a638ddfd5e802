# Residual PPO: the policy's action, scaled by residual_scale, corrects the paper's feedforward.
DEAActuator-v0:
  n_timesteps: !!float 3e5
  n_envs: 4
  residual_scale: 0.1
  policy: 'MlpPolicy'
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(log_std_init=-1.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
