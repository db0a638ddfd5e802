# TD3 from scratch: the policy's action is the (scaled) voltage. rl-zoo3 format.
# Batched as sac.yml: 64 envs, 4 gradient steps of 512 per step of all of them (1/16 per env step).
DEAActuator-v0:
  n_timesteps: !!float 3e5
  n_envs: 64
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  buffer_size: 1000000
  batch_size: 512
  learning_starts: 10000
  gamma: 0.98
  train_freq: 1
  gradient_steps: 4
  noise_type: 'normal'
  noise_std: 0.1
  vec_env_wrapper:
    - baselines.rl.envs.FailureCost:
        gamma: 0.98
  policy_kwargs: "dict(net_arch=[64, 64])"
