# SAC from scratch: the policy's action is the (scaled) voltage. rl-zoo3 format.
# dea-gym train steps the 64 training envs as one batched env (SB3VecEnv); every step of all 64
# (train_freq 1) is followed by 4 gradient steps of 512 samples: 1/16 gradient step per env step.
DEAActuator-v0:
  n_timesteps: !!float 3e5
  n_envs: 64
  policy: 'MlpPolicy'
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  batch_size: 512
  learning_starts: 10000
  gamma: 0.98
  tau: 0.01
  train_freq: 1
  gradient_steps: 4
  ent_coef: 'auto'
  vec_env_wrapper:
    - baselines.rl.envs.FailureCost:
        gamma: 0.98
  policy_kwargs: "dict(net_arch=[64, 64])"
