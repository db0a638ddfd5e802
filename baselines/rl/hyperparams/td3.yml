# Written by `dea-gym tune --algo td3 --out results/tuning --final --wall-clock 600`: trial 4 of the study in results/tuning/td3 (of 20 finished),
# its best validation within 600 s 44.004 um (the feedforward 5.804 um on the same episodes).
# Budget: 600 s of training at the 574 env steps/s of its retimed run = 344512 env steps (dea_gym tune's FINAL_WALL_CLOCK rule).
# Copied over baselines/rl/hyperparams/td3.yml, it is trained by `dea-gym train --algo td3 --seeds 0-4 --executor process --workers 2 --plant twin --eval-freq 20000 --val-episodes 20 --install`.
DEAActuator-v0:
  n_timesteps: 344512
  n_envs: 64
  policy: MlpPolicy
  learning_rate: 0.00037906794412144944
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.98
  train_freq: 1
  gradient_steps: 16
  noise_type: normal
  noise_std: 0.2
  vec_env_wrapper:
  - baselines.rl.envs.FailureCost:
      gamma: 0.98
  policy_kwargs: dict(net_arch=[128, 128])
  tau: 0.02
