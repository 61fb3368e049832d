name: open_loop_square_inertia_10V
about: >-
  Open loop (no position controller): a +-10 V speed command (3000 rpm) square
  wave at 8 Hz for 1 s into the servo drive, the 0.32 kg.m2 inertia on the lever, thesis §4.2.1 (square waves
  1-10 V at 4-8 Hz). The piston ramps at D w / A = 347 mm/s between -11 mm and about
  10.7 mm (clear of the +-20 mm end stops).
system: open_loop
parameters:
  LoadBench.J_load: 0.32 kg.m2
  LoadBench.x_start: -11 mm
inputs:
  Servomotor.u_cmd: {signal: square, amplitude: 10 V, frequency: 8 Hz}
  LoadBench.T_ext: 0 N.m
master: {algorithm: gauss-seidel, step: 0.1 ms, order: 2}
stop_time: 1 s
record: [Hydraulics.F_hyd, LoadBench.F_fric]
checks:
  - {name: motor_speed, role: read-back, metric: value_at, signal: Servomotor.w, time: 0.5595 s,
     near: 3000 rpm, tol: 3 %, source: "thesis §4.2.1.1 (10 V = 3000 rpm; ±10 V = ±3000 rpm, §3.2)",
     known_miss: {reason: "as open_loop_square_alone_10V::motor_speed (back-calculation anti-windup, not a voltage,
       current or speed limit): 2123 rpm at the end of the half period (2050 rpm with the
       drive before 2026-12-24)",
       value: 2123 rpm, margin: 2 %}}
     # at the end of the third positive half period, when the drive's speed loop has settled
  - {name: ramp_slope, role: held-out, metric: slope, signal: x, window: [0.5312 s, 0.5595 s],
     near: 347.0 mm/s, tol: 5 %,
     source: "thesis §4.2.1.1 (slopes match the measurement); 10/10 of 347 mm/s (Table 6)",
     known_miss: {reason: "the drive reaches only 2123 rpm in the half period (see motor_speed: back-calculation
       anti-windup); the slope window starts while the inertia still accelerates at the
       current limit, which the identification of 2026-12-24 set to 49.6 A (was 100 A: the
       slope was 185 mm/s)",
       value: 175 mm/s, margin: 2 %}}
     # 5 %, as for the 3 V slope (open_loop_square_alone): the command scaling is exact; the
     # pump's leakage (~1.4 %) and the reading of a ~22 mm ramp from the plot remain (was
     # 10 %, set with the check; a miss either way)
  - {name: relief_pressure, role: read-back, metric: max, signal: p_a, max: 210 bar,
     source: "thesis §3.4 (relief valves at 210 bar)"}
  - {name: relief_pressure_b, role: read-back, metric: max, signal: p_b, max: 210 bar,
     source: "thesis §3.4 (relief valves at 210 bar)"}
  - {name: stroke, role: read-back, metric: abs_max, signal: LoadBench.x, max: 20 mm, source: "Table 2 (stroke ±20 mm)"}
