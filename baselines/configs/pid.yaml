# Gains of the PID agents (baselines/pid.py, baselines/feedforward_pid.py), normalised by the
# paper model's static stiffness k / L1A: kp dimensionless, ki 1/s, kd s, tf s (derivative filter),
# tt s (back-calculation anti-windup tracking time).
# Made by: python -m baselines.tune_pid --agents NAME --episodes 6 --iterations 40
# (Nelder-Mead on 6 training references on randomised instances of each of twin, twin-offset,
# twin-creep and nominal, seeds 8000-8005; never the paper tasks or the evaluation plants; gains
# with less than 3 dB of gain margin or 30 degrees of phase margin on the linearised loop of one
# plant profile, those of the out-of-distribution and disturbance tracks included, are refused),
# on the twins of twin data v2 (2026-12-16). The margins: python -m baselines.pid_margins.
pid:  # mean e_rms 13.400 um on 6 training episodes of each of the four profiles
  kp: 0.0475592
  ki: 22.3812
  kd: 7.45654e-05
  tf: 0.0168307
  tt: 0.0168307
feedforward+pid:  # mean e_rms 3.847 um on 6 training episodes of each of the four profiles
  kp: 9.8928e-05
  ki: 77.7484
  kd: 0.00059067
  tf: 0.0005
  tt: 0.0027563
