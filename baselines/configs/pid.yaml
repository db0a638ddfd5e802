# Gains of the PID agents (baselines/pid.py, baselines/feedforward_pid.py), normalised by the
# paper model's static stiffness k / L1A: kp dimensionless, ki 1/s, kd s, tf s (derivative filter),
# tt s (back-calculation anti-windup tracking time).
# Provisional hand-picked values (a few trial runs on training references, paper model plus 3 um
# sensor noise); to be replaced by the output of `python -m baselines.tune_pid` (Nelder-Mead on
# training references and randomised plants, never the paper tasks or the evaluation plants).
pid:
  kp: 1.0
  ki: 30.0
  kd: 0.003
  tf: 0.001
  tt: 0.01
feedforward+pid:
  kp: 0.3
  ki: 20.0
  kd: 0.001
  tf: 0.002
  tt: 0.01
