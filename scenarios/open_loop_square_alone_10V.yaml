name: open_loop_square_alone_10V
about: >-
  Open loop (no position controller): a +-10 V speed command (3000 rpm) square
  wave at 8 Hz for 1 s into the servo drive, the actuator alone, thesis §4.2.1 (square waves
  1-10 V at 4-8 Hz). The piston ramps at D w / A = 347 mm/s between -11 mm and about
  10.7 mm (clear of the +-20 mm end stops).
system: open_loop
parameters:
  LoadBench.J_load: 0 kg.m2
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
     known_miss: {reason: "the drive model's speed PI uses back-calculation anti-windup (k_aw_w = 165 1/s): while
       the current is at its 49.6 A limit the integrator is tracked to the limit minus the
       proportional term, which after a -3000 to +3000 rpm reversal is several times the
       limit, so it ends far on the other side and unwinds with the 43 ms integral time:
       2257 rpm at the end of the 62.5 ms half period (2109 rpm with the drive before
       2026-12-24). Not the voltage, current or speed limit: the same drive with clamping
       anti-windup (Servomotor.aw_clamp_w = 1) reaches 3034 rpm and 301 mm/s here, but
       with the gains identified for back-calculation the step figures move off (336 mm/s:
       356; 288 mm/s: 341). The thesis gives no figure for 10 V (it compares the 3 V test,
       §4.2.1.1)",
       value: 2257 rpm, margin: 2 %}}
     # at the end of the third positive half period, when the drive's speed loop has settled
  - {name: ramp_slope, role: held-out, metric: slope, signal: x, window: [0.5312 s, 0.5595 s],
     near: 347.0 mm/s, tol: 5 %,
     source: "thesis §4.2.1.1 (slopes match the measurement); 10/10 of 347 mm/s (Table 6)",
     known_miss: {reason: "the drive reaches only 2257 rpm in the half period (see motor_speed: back-calculation
       anti-windup; with clamping, Servomotor.aw_clamp_w = 1, the slope is 301 mm/s)",
       value: 212 mm/s, margin: 2 %}}
     # 5 %, as for the 3 V slope (open_loop_square_alone): the command scaling is exact; the
     # pump's leakage (~1.4 %) and the reading of a ~22 mm ramp from the plot remain (was
     # 10 %, set with the check; a miss either way)
  - {name: relief_pressure, role: read-back, metric: max, signal: p_a, max: 210 bar,
     source: "thesis §3.4 (relief valves at 210 bar)"}
  - {name: relief_pressure_b, role: read-back, metric: max, signal: p_b, max: 210 bar,
     source: "thesis §3.4 (relief valves at 210 bar)"}
  - {name: stroke, role: read-back, metric: abs_max, signal: LoadBench.x, max: 20 mm, source: "Table 2 (stroke ±20 mm)"}
