name: step_alone
about: >-
  Closed-loop 20 mm position step of the actuator alone (no inertia, no load),
  K_p = 45000 rad/s/m (thesis §4.2.2.1). From -10 mm to +10 mm (LoadBench.x_start) so
  that it stays clear of the +-20 mm end stops (docs/modelica.md). The thesis gives no
  figures for this test beyond the requirements, so the checks are Tables 2, 3 and 6.
system: closed_loop
parameters:
  LoadBench.J_load: 0 kg.m2
  LoadBench.x_start: -10 mm
  Controller.Kp: 45000 rad/s/m
inputs:
  Controller.x_ref: {signal: step, time: 0.05 s, offset: -10 mm, height: 20 mm}
  LoadBench.T_ext: 0 N.m
master: {algorithm: gauss-seidel, step: 0.1 ms, order: 2, step_multiples: {Controller: 10}}
stop_time: 0.5 s
checks:
  - {name: rise_time_req, role: requirement, metric: rise_time, signal: x, max: 120 ms, source: "Table 3 (rise time 0.120 s)"}
  - {name: settling_time_req, role: requirement, metric: settling_time, signal: x, band: 1 %, max: 240 ms,
     source: "Table 3 (settling time 0.240 s, 1 % band)"}
  - {name: overshoot_req, role: requirement, metric: overshoot, signal: x, max: 10 %, source: "Table 3 (overshoot <= 10 %)"}
  - {name: undershoot_req, role: requirement, metric: undershoot, signal: x, max: 1 %, source: "Table 3 (undershoot <= 1 %)"}
  - {name: steady_state_error_req, role: requirement, metric: steady_state_error, signal: x, max: 0.2 mm,
     source: "Table 3 (steady-state error allowed 0.2 mm)"}
  - {name: no_load_velocity, role: requirement,
     metric: peak_region_speed, signal: LoadBench.x, speed: Servomotor.w, level: 95 %, min: 300 mm/s,
     source: "Table 2 (no-load velocity 300 mm/s)"}
  - {name: max_velocity, role: read-back, metric: peak_speed, signal: LoadBench.v, near: 347 mm/s, tol: 5 %,
     source: "Table 6 (max cylinder velocity 347 mm/s = D x 3000 rpm / A)"}
     # 5 %: the speed command saturates at 3000 rpm; what remains is the pump's leakage
     # (~1.4 % at full speed, §4.1.2) and the drive's speed error at full command
