# Written by `dea-gym tune --algo residual-sac --out results/tuning --final --wall-clock 600`: trial 18 of the study in results/tuning/residual-sac (of 20 finished),
# its best validation within 600 s 4.122 um (the feedforward 6.513 um on the same episodes).
# Budget: 600 s of training at the 404 env steps/s of its retimed run = 242176 env steps (dea_gym tune's FINAL_WALL_CLOCK rule).
# Copied over baselines/rl/hyperparams/residual-sac.yml, it is trained by `dea-gym train --algo residual-sac --seeds 0-4 --executor process --workers 2 --plant twin,twin-offset,twin-creep --eval-freq 20000 --val-episodes 20 --install`.
DEAActuator-v0:
  n_timesteps: 242176
  n_envs: 64
  residual_scale: 0.05
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  learning_rate: 0.0003793365943321285
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 16
  ent_coef: auto_0.05
  policy_kwargs: dict(net_arch=[128, 128])
