# Written by `dea-gym tune --algo ppo --out results/tuning --final --wall-clock 600`: trial 12 of the study in results/tuning/ppo (of 20 finished),
# its best validation within 600 s 4.923 um (the feedforward 5.804 um on the same episodes).
# Budget: 600 s of training at the 3904 env steps/s of its retimed run = 2326528 env steps (dea_gym tune's FINAL_WALL_CLOCK rule).
# Copied over baselines/rl/hyperparams/ppo.yml, it is trained by `dea-gym train --algo ppo --seeds 0-4 --executor process --workers 2 --plant twin --eval-freq 500000 --val-episodes 20 --install`.
DEAActuator-v0:
  n_timesteps: 2326528
  n_envs: 1024
  policy: MlpPolicy
  n_steps: 16
  batch_size: 4096
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: 0.0005914632643277764
  clip_range: 0.3
  ent_coef: 0.0
  normalize: dict(norm_obs=False, norm_reward=True)
  policy_kwargs: 'dict(net_arch={''pi'': [256, 256], ''vf'': [256, 256]}, log_std_init=-1.5)'
