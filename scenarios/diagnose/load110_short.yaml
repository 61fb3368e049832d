name: diag_load110_short
about: >-
  Diagnosis test scenario (docs/diagnose.md): a shortened step_inertia_load110 — the
  0.32 kg.m2 inertia holds -10 mm against 110 N.m applied at 0.05 s, steps to +10 mm at
  0.3 s and holds again. Shows the leakages (holding at 36 bar, low pump speed) and the
  oil-column compliance (entrained air) in the step's accelerations.
system: closed_loop
parameters:
  LoadBench.J_load: 0.32 kg.m2
  LoadBench.x_start: -10 mm
  Controller.Kp: 45000 rad/s/m
inputs:
  Controller.x_ref: {signal: step, time: 0.3 s, offset: -10 mm, height: 20 mm}
  LoadBench.T_ext: {signal: step, time: 0.05 s, height: 110 N.m}
master: {algorithm: gauss-seidel, step: 0.1 ms, step_multiples: {Controller: 10}}
stop_time: 0.6 s
