# Written by `dea-gym tune --algo sac --out results/tuning --final --wall-clock 600`: the ablation of final.yml beside it, trial 20 of the study in results/tuning/sac at 64 gradient steps
# per step of the 64 envs (1 per env step, as SB3's defaults on one env), on the same wall clock.
# Budget: 600 s of training at the 128 env steps/s of its run at that ratio (results/tuning/sac/sb3-ratio/20.json, 100032 env steps,
# best validation 49.653 um) = 76992 env steps (dea_gym tune's FINAL_WALL_CLOCK rule).
# Trained by `dea-gym train --algo sac --config results/tuning/sac/final-sb3-ratio.yml --name sac-sb3-ratio --seeds 0-4 --executor process --workers 2 --plant twin --eval-freq 20000 --val-episodes 20 --out runs`; not shipped, its runs are
# recorded by `python -m baselines.rl.unshipped --config results/tuning/sac/final-sb3-ratio.yml runs/DEAActuator-v0__sac-sb3-ratio__*`.
DEAActuator-v0:
  n_timesteps: 76992
  n_envs: 64
  policy: MlpPolicy
  learning_rate: 0.0001804465574190525
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.95
  tau: 0.01
  train_freq: 1
  gradient_steps: 64
  ent_coef: auto
  vec_env_wrapper:
  - baselines.rl.envs.FailureCost:
      gamma: 0.98
  policy_kwargs: dict(net_arch=[128, 128])
