# Written by `dea-gym tune --algo residual-ppo --out results/tuning --final --wall-clock 600`: trial 10 of the study in results/tuning/residual-ppo (of 20 finished),
# its best validation within 600 s 1.861 um (the feedforward 6.513 um on the same episodes).
# Budget: 600 s of training at the 20658 env steps/s of its retimed run = 12386304 env steps (dea_gym tune's FINAL_WALL_CLOCK rule).
# Copied over baselines/rl/hyperparams/residual-ppo.yml, it is trained by `dea-gym train --algo residual-ppo --seeds 0-4 --executor process --workers 2 --plant twin,twin-offset,twin-creep --eval-freq 500000 --val-episodes 20 --install`.
DEAActuator-v0:
  n_timesteps: 12386304
  n_envs: 1024
  residual_scale: 0.2
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  n_steps: 32
  batch_size: 1024
  n_epochs: 3
  gamma: 0.95
  gae_lambda: 0.98
  learning_rate: 0.000527150760806277
  clip_range: 0.1
  ent_coef: 0.0
  normalize: dict(norm_obs=False, norm_reward=True)
  policy_kwargs: 'dict(net_arch={''pi'': [128, 128], ''vf'': [128, 128]}, log_std_init=-2.0)'
