name: diag_open_loop_square_short
about: >-
  Diagnosis test scenario (docs/diagnose.md): open_loop_square_alone cut to 0.5 s — a
  +-3 V, 4 Hz square speed command, the actuator alone. Constant-speed runs in both
  directions with reversals through zero speed: shows friction (its direction
  dependence and Stribeck drop) in the position drift and the load pressure.
system: open_loop
parameters:
  LoadBench.J_load: 0 kg.m2
  LoadBench.x_start: 0 mm
inputs:
  Servomotor.u_cmd: {signal: square, amplitude: 3 V, frequency: 4 Hz}
  LoadBench.T_ext: 0 N.m
master: {algorithm: gauss-seidel, step: 0.1 ms}
stop_time: 0.5 s
