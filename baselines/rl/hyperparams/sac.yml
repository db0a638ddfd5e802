# Written by `dea-gym tune --algo sac --out results/tuning --final --wall-clock 600`: trial 20 of the study in results/tuning/sac (of 20 finished),
# its best validation within 600 s 30.825 um (the feedforward 5.804 um on the same episodes).
# Budget: 600 s of training at the 1191 env steps/s of its retimed run = 714752 env steps (dea_gym tune's FINAL_WALL_CLOCK rule).
# Copied over baselines/rl/hyperparams/sac.yml, it is trained by `dea-gym train --algo sac --seeds 0-4 --executor process --workers 2 --plant twin --eval-freq 20000 --val-episodes 20 --install`.
DEAActuator-v0:
  n_timesteps: 714752
  n_envs: 64
  policy: MlpPolicy
  learning_rate: 0.0001804465574190525
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.95
  tau: 0.01
  train_freq: 1
  gradient_steps: 4
  ent_coef: auto
  vec_env_wrapper:
  - baselines.rl.envs.FailureCost:
      gamma: 0.98
  policy_kwargs: dict(net_arch=[128, 128])
