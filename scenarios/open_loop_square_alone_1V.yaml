name: open_loop_square_alone_1V
about: >-
  Open loop (no position controller): a +-1 V speed command (300 rpm) square
  wave at 4 Hz for 1 s into the servo drive, the actuator alone, thesis §4.2.1 (square waves
  1-10 V at 4-8 Hz). The piston ramps at D w / A = 35 mm/s between 0 mm and about
  4.3 mm (clear of the +-20 mm end stops).
system: open_loop
parameters:
  LoadBench.J_load: 0 kg.m2
  LoadBench.x_start: 0 mm
inputs:
  Servomotor.u_cmd: {signal: square, amplitude: 1 V, frequency: 4 Hz}
  LoadBench.T_ext: 0 N.m
master: {algorithm: gauss-seidel, step: 0.1 ms, order: 2}
stop_time: 1 s
record: [Hydraulics.F_hyd, LoadBench.F_fric]
checks:
  - {name: motor_speed, role: read-back, metric: value_at, signal: Servomotor.w, time: 0.6220 s,
     near: 300 rpm, tol: 3 %, source: "thesis §4.2.1.1 (1 V = 300 rpm; ±10 V = ±3000 rpm, §3.2)"}
     # at the end of the third positive half period, when the drive's speed loop has settled
  - {name: ramp_slope, role: held-out, metric: slope, signal: x, window: [0.5625 s, 0.6220 s],
     near: 34.7 mm/s, tol: 10 %,
     source: "thesis §4.2.1.1 (slopes match the measurement); 1/10 of 347 mm/s (Table 6)"}
     # 10 %, twice the 3 V slope's 5 %: the ramp is ~4 mm per half period, so the same
     # reading error of the thesis's plot (~0.2 mm) is a 3x larger fraction; the command
     # scaling is exact, the pump's leakage (~1.4 %) remains
  - {name: relief_pressure, role: read-back, metric: max, signal: p_a, max: 210 bar,
     source: "thesis §3.4 (relief valves at 210 bar)"}
  - {name: relief_pressure_b, role: read-back, metric: max, signal: p_b, max: 210 bar,
     source: "thesis §3.4 (relief valves at 210 bar)"}
  - {name: stroke, role: read-back, metric: abs_max, signal: LoadBench.x, max: 20 mm, source: "Table 2 (stroke ±20 mm)"}
