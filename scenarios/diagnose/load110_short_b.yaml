name: diag_load110_short_b
about: >-
  Held-out companion of load110_short.yaml (docs/diagnose.md): same bench, other inputs —
  90 N.m applied at 0.1 s, a 15 mm step at 0.25 s. The diagnosis drives the model with
  the measured inputs, so data from this run can be held out against a fit on the other.
system: closed_loop
parameters:
  LoadBench.J_load: 0.32 kg.m2
  LoadBench.x_start: -10 mm
  Controller.Kp: 45000 rad/s/m
inputs:
  Controller.x_ref: {signal: step, time: 0.25 s, offset: -10 mm, height: 15 mm}
  LoadBench.T_ext: {signal: step, time: 0.1 s, height: 90 N.m}
master: {algorithm: gauss-seidel, step: 0.1 ms, step_multiples: {Controller: 10}}
stop_time: 0.6 s
