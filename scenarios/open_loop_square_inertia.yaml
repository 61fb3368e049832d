name: open_loop_square_inertia
about: >-
  Open loop (no position controller): a +-3 V speed command (3 V = 900 rpm) square wave
  at 4 Hz for 1 s into the servo drive, the 0.32 kg.m2 inertia on the lever (145 kg equivalent at the rod), thesis §4.2.1. The piston ramps at
  D w / A = 104 mm/s between 0 and about +13.5 mm (mid-stroke start, within the
  +-20 mm end stops).
system: open_loop
parameters:
  LoadBench.J_load: 0.32 kg.m2
  LoadBench.x_start: 0 mm
inputs:
  Servomotor.u_cmd: {signal: square, amplitude: 3 V, frequency: 4 Hz}
  LoadBench.T_ext: 0 N.m
master: {algorithm: gauss-seidel, step: 0.2 ms, order: 2}
stop_time: 1 s
record: [Hydraulics.F_hyd, LoadBench.F_fric]
checks:
  - {name: motor_speed_3V, role: read-back, metric: value_at, signal: Servomotor.w, time: 0.37 s,
     near: 900 rpm, tol: 3 %, source: "thesis §4.2.1.1 (3 V = 900 rpm; ±10 V = ±3000 rpm, §3.2)"}
     # at the end of a half period, when the drive's speed loop has settled; 3 %: the
     # drive's speed error at constant command (its gains are estimated, §4.1.3)
  - {name: ramp_slope, role: held-out, metric: slope, signal: x, window: [0.28 s, 0.37 s],
     near: 104 mm/s, tol: 5 %,
     source: "thesis §4.2.1.1 (slopes match the measurement); 104 mm/s = 3/10 of 347 mm/s (Table 6)",
     known_miss: {reason: "with the inertia the drive's speed overshoots 900 rpm after each reversal and settles
       with its 43 ms integral time, so the mean motor speed over the slope window 0.28-0.37 s
       lies above 900 rpm and the slope is 110 mm/s (+6 %; 113.4 mm/s with the drive before
       2026-12-24; the actuator alone now meets its 5 %); the thesis: the slopes match, the
       load pressure differs where it peaks (§4.2.1.1, Fig. 81-82)",
       value: 110 mm/s, margin: 2 %}}
     # 5 % (as first declared, before any model value; 9f60e10 widened it to 10 % after
     # seeing the model's value, undone here): the command scaling 3 V = 900 rpm is exact;
     # what remains is the pump's leakage (~1.4 %, §4.1.2) and the reading of a slope
     # from the thesis's plot (a ~13 mm ramp over ~0.12 s)
  - {name: relief_pressure, role: read-back, metric: max, signal: p_a, max: 210 bar,
     source: "thesis §3.4 (relief valves at 210 bar)"}
  - {name: relief_pressure_b, role: read-back, metric: max, signal: p_b, max: 210 bar,
     source: "thesis §3.4 (relief valves at 210 bar)"}
  - {name: stroke, role: read-back, metric: abs_max, signal: LoadBench.x, max: 20 mm, source: "Table 2 (stroke ±20 mm)"}
