# Gains of the PID agents (baselines/pid.py, baselines/feedforward_pid.py), normalised by the
# paper model's static stiffness k / L1A: kp dimensionless, ki 1/s, kd s, tf s (derivative filter),
# tt s (back-calculation anti-windup tracking time).
# Made by: python -m baselines.tune_pid --plant twin --agents NAME --iterations 40 --episodes 8
# (Nelder-Mead on 8 training references on randomised twin plants, seeds 8000-8007; never the
# paper tasks or the evaluation plants), on the twin calibrated 2026-12-14 20:25 UTC (2 ms sensor
# latency, 148 Hz amplifier). With that latency a derivative soon removes damping instead of adding
# it, which is why both searches ended with a small kd.
pid:  # mean e_rms 11.600 um on the 8 training episodes
  kp: 0.0448121
  ki: 51.098
  kd: 5.08572e-05
  tf: 0.0227676
  tt: 0.0227676
feedforward+pid:  # mean e_rms 4.643 um on the 8 training episodes
  kp: 0.000953027
  ki: 9.63002
  kd: 9.29173e-05
  tf: 0.0005
  tt: 0.00310624
