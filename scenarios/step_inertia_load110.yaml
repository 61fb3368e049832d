name: step_inertia_load110
about: >-
  Closed-loop 20 mm step with the 0.32 kg.m2 inertia against a 110 N.m external load
  at the lever pivot (110 N.m / 0.0486 m = 2263 N at the rod, about 36 bar load
  pressure), thesis §4.3, Fig. 90. The load motor applies the torque at 0.05 s; the
  actuator holds -10 mm against it, then steps to +10 mm at 0.5 s (from -10 mm so that
  it stays clear of the +-20 mm end stops, docs/modelica.md). The torque resists
  x > 0.
system: closed_loop
parameters:
  LoadBench.J_load: 0.32 kg.m2
  LoadBench.x_start: -10 mm
  Controller.Kp: 45000 rad/s/m
inputs:
  Controller.x_ref: {signal: step, time: 0.5 s, offset: -10 mm, height: 20 mm}
  LoadBench.T_ext: {signal: step, time: 0.05 s, height: 110 N.m}
master: {algorithm: gauss-seidel, step: 1 ms, order: 2, step_multiples: {Controller: 1}}
stop_time: 1 s
record: [Hydraulics.F_hyd, LoadBench.F_fric]
checks:
  - {name: load_force_hold, role: read-back, metric: final_value, signal: Hydraulics.F_hyd, window: [0.4 s, 0.5 s],
     near: 2232 N, tol: 3 %,
     source: "thesis §4.3 (36 bar load pressure while holding; 36 bar x 620 mm2 = 2232 N)"}
     # A (p_a - p_b): the load pressure as a force; 3 %: the thesis rounds to 36 bar
     # (2263 N / 620 mm2 = 36.5 bar)
  - {name: load_pressure_hold, role: read-back, metric: final_value, signal: Hydraulics.dp, window: [0.4 s, 0.5 s],
     near: 36 bar, tol: 5 %, source: "thesis §4.3 (36 bar load pressure while holding 110 N.m)"}
  - {name: load_force_2263, role: read-back, metric: final_value, signal: Hydraulics.F_hyd, window: [0.4 s, 0.5 s],
     near: 2263 N, tol: 10 %, source: "thesis §4.3 (110 N.m / 0.0486 m = 2263 N at the rod)"}
  - {name: motor_speed_hold, role: held-out, metric: final_value, signal: Servomotor.w, window: [0.4 s, 0.5 s],
     near: 88 rpm, tol: 10 %, source: "thesis §4.3 (motor about 88 rpm while holding the load)",
     known_miss: {reason: "holding the load, the pump runs only to replace its internal leakage at
       36 bar; the model takes that leakage from the Table 7 map and needs about 106 rpm, the
       bench 88 rpm: the thesis (ch. 5) names the pump leakage at low speed and high pressure
       as not represented by its model",
       value: 105.7 rpm, margin: 2 %}}
     # 10 %: a low motor speed read from the drive, resolution of the figure
  - {name: steady_state_error_fig90, role: held-out, metric: steady_state_error, signal: x, window: {last: 0.1 s},
     near: 0.2 mm, tol: 10 %, source: "thesis §4.3 (steady-state error 0.2 mm under 110 N.m)",
     known_miss: {reason: "a proportional loop holds the load with the error w_hold / K_p; with the
       model's 106 rpm holding speed (see motor_speed_hold) that is 0.25 mm; the thesis
       says its model's error differs for the same reason (leakage at low speed and high
       pressure not captured)",
       value: 0.2491 mm, margin: 2 %}}
     # 10 % = 0.02 mm: the LVDT noise is about 3 µm, the figure is given to 0.1 mm
  - {name: mean_speed_fig90, role: fitted,
     metric: peak_region_speed, signal: LoadBench.x, speed: Servomotor.w, level: 95 %,
     window: [0.5 s, end], near: 288 mm/s, tol: 5 %,
     source: "thesis §4.3, Fig. 90-91 (288 mm/s: the average cylinder speed over the peak-speed region of the servomotor)",
     known_miss: {reason: "averaged as the thesis averages (peak-speed region of the drive after the step), the
       model gives 306 mm/s, +6.3 %: the model loses 6.7 % from no load (328 mm/s) to 110
       N.m, the bench 14 % (336 to 288 mm/s). The thesis puts 36 of those 48 mm/s on the
       servomotor not reaching its reference speed under load (§4.3), a loaded response its
       drive model lacks (estimated unloaded, §4.1.3) and ours too; a drive tuning that meets
       288 mm/s misses 336 mm/s (docs/identification.md, the trade-off; 307 mm/s with the
       drive before 2026-12-24)",
       value: 306 mm/s, margin: 2 %}}
     # like for like: the thesis divides the cylinder's displacement by the duration of the
     # servomotor's peak-speed region (§4.3), so does peak_region_speed (region: motor speed
     # within 95 % of its peak, chosen before the model's value was seen).  5 % (as first
     # declared; 9f60e10 widened it to 10 % after seeing the model's value, undone here):
     # a displacement and a duration read from the plots of Fig. 90-91
  - {name: loaded_velocity_req, role: requirement,
     metric: peak_region_speed, signal: LoadBench.x, speed: Servomotor.w, level: 95 %,
     window: [0.5 s, end], min: 265 mm/s,
     source: "Table 2 (loaded velocity 265 mm/s at 2000 N; the load here is 2263 N)"}
  - {name: steady_state_error_req, role: requirement, metric: steady_state_error, signal: x, window: {last: 0.1 s},
     max: 0.2 mm, source: "Table 3 (steady-state error allowed 0.2 mm)",
     known_miss: {reason: "0.25 mm under this load: see steady_state_error_fig90",
       value: 0.2491 mm, margin: 2 %}}
  - {name: rise_time_req, role: requirement, metric: rise_time, signal: x, t0: 0.5 s, max: 120 ms, source: "Table 3 (rise time 0.120 s)"}
  - {name: settling_time_req, role: requirement, metric: settling_time, signal: x, t0: 0.5 s, band: 1 %, max: 240 ms,
     source: "Table 3 (settling time 0.240 s, 1 % band)"}
  - {name: overshoot_req, role: requirement, metric: overshoot, signal: x, t0: 0.5 s, max: 10 %, source: "Table 3 (overshoot <= 10 %)"}
