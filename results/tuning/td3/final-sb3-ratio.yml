# Written by `dea-gym tune --algo td3 --out results/tuning --final --wall-clock 600`: the ablation of final.yml beside it, trial 4 of the study in results/tuning/td3 at 64 gradient steps
# per step of the 64 envs (1 per env step, as SB3's defaults on one env), on the same wall clock.
# Budget: 600 s of training at the 189 env steps/s of its run at that ratio (results/tuning/td3/sb3-ratio/4.json, 100032 env steps,
# best validation 57.447 um) = 113408 env steps (dea_gym tune's FINAL_WALL_CLOCK rule).
# Trained by `dea-gym train --algo td3 --config results/tuning/td3/final-sb3-ratio.yml --name td3-sb3-ratio --seeds 0-4 --executor process --workers 2 --plant twin --eval-freq 20000 --val-episodes 20 --out runs`; not shipped, its runs are
# recorded by `python -m baselines.rl.unshipped --config results/tuning/td3/final-sb3-ratio.yml runs/DEAActuator-v0__td3-sb3-ratio__*`.
DEAActuator-v0:
  n_timesteps: 113408
  n_envs: 64
  policy: MlpPolicy
  learning_rate: 0.00037906794412144944
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.98
  train_freq: 1
  gradient_steps: 64
  noise_type: normal
  noise_std: 0.2
  vec_env_wrapper:
  - baselines.rl.envs.FailureCost:
      gamma: 0.98
  policy_kwargs: dict(net_arch=[128, 128])
  tau: 0.02
