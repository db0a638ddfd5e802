# Written by `dea-gym tune --algo residual-td3 --out results/tuning --final --wall-clock 600`: trial 21 of the study in results/tuning/residual-td3 (of 20 finished),
# its best validation within 600 s 4.867 um (the feedforward 6.513 um on the same episodes).
# Budget: 600 s of training at the 356 env steps/s of its retimed run = 213824 env steps (dea_gym tune's FINAL_WALL_CLOCK rule).
# Copied over baselines/rl/hyperparams/residual-td3.yml, it is trained by `dea-gym train --algo residual-td3 --seeds 0-4 --executor process --workers 2 --plant twin,twin-offset,twin-creep --eval-freq 20000 --val-episodes 20 --install`.
DEAActuator-v0:
  n_timesteps: 213824
  n_envs: 64
  residual_scale: 0.1
  sensor_zero: tare
  sensor_offset: 5.0e-06
  policy: MlpPolicy
  learning_rate: 7.575723516080051e-05
  buffer_size: 1000000
  batch_size: 1024
  learning_starts: 10000
  gamma: 0.98
  train_freq: 1
  gradient_steps: 16
  noise_type: normal
  noise_std: 0.2
  policy_kwargs: dict(net_arch=[128, 128])
  tau: 0.01
