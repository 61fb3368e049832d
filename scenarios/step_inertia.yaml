name: step_inertia
about: >-
  Closed-loop 20 mm position step with the 0.32 kg.m2 inertia on the lever (145 kg
  equivalent at the rod), K_p = 45000 rad/s/m (thesis §4.2.2.2, Fig. 85). The step goes
  from -10 mm to +10 mm (LoadBench.x_start) so that it stays clear of the +-20 mm end
  stops (docs/modelica.md).
system: closed_loop
parameters:
  LoadBench.J_load: 0.32 kg.m2
  LoadBench.x_start: -10 mm
  Controller.Kp: 45000 rad/s/m
inputs:
  Controller.x_ref: {signal: step, time: 0.05 s, offset: -10 mm, height: 20 mm}
  LoadBench.T_ext: 0 N.m
master: {algorithm: gauss-seidel, step: 0.5 ms, order: 2, step_multiples: {Controller: 2}}
stop_time: 0.5 s
record: [LoadBench.F_fric, Hydraulics.F_hyd]
checks:
  # the measured step response (Fig. 85)
  - {name: rise_time_5_95, role: fitted, metric: rise_time, signal: x, band: 5-95 %, near: 60 ms, tol: 10 %,
     source: "thesis §4.2.2.2, Fig. 85 (rise 5-95 % 60 ms)"}
     # 10 %: the figure is read from a plot sampled at 1 kHz; the rise time is set by the
     # speed saturation (3000 rpm), which the model reproduces to ~1 %
  - {name: peak_speed, role: fitted,
     metric: peak_region_speed, signal: LoadBench.x, speed: Servomotor.w, level: 95 %, near: 336 mm/s, tol: 3 %,
     source: "thesis §4.2.2.2, Fig. 85-86 (336 mm/s: the average cylinder speed over the peak-speed region of the servomotor)"}
     # like for like: the thesis's average over the servomotor's peak-speed region (motor
     # speed within 95 % of its peak), not max |v|
     # 3 % (issue 4): the speed at saturation is set by D x 3000 rpm / A = 347 mm/s less the
     # pump's volumetric losses (~1.4 % at full speed, §4.1.2) and the drive's droop
  - {name: steady_state_error, role: held-out, metric: steady_state_error, signal: x, near: 0.01 mm, tol: 0.01 mm,
     source: "thesis §4.2.2.2, Fig. 85 (steady-state error 0.01 mm)"}
     # absolute 0.01 mm: the figure is at the LVDT's noise level (about 3 µm, §3.6)
  - {name: settling_time_fig85, role: held-out, metric: settling_time, signal: x, band: 1 %, near: 58 ms, tol: 25 %,
     source: "thesis §4.2.2.2, Fig. 85 (settling 58 ms)",
     known_miss: {reason: "the model overshoots (4.6 %) and rings on the 145 kg load, so it enters the 1 % band
       only after 172 ms (no drive tuning within the plausible bounds brings it near 58 ms,
       docs/identification.md). The thesis's own model overshoots too: 'During settling period,
       the model data makes an overshoot; unlikely, the measurement data has an undershoot
       response and then it settles. Overshoot is due to the deviation occurred in the
       servomotor responses between the model and the test response' (§4.2.2.2); it also names
       oscillations of the servomotor speed and the structural flexibility of the test assembly
       for the measured reverse motion",
       value: 172.3 ms, margin: 2 %}}
  # the requirements (Table 3)
  - {name: rise_time_req, role: requirement, metric: rise_time, signal: x, max: 120 ms, source: "Table 3 (rise time 0.120 s)"}
  - {name: settling_time_req, role: requirement, metric: settling_time, signal: x, band: 1 %, max: 240 ms,
     source: "Table 3 (settling time 0.240 s, 1 % band)"}
  - {name: overshoot_req, role: requirement, metric: overshoot, signal: x, max: 10 %, source: "Table 3 (overshoot <= 10 %)"}
  - {name: undershoot_req, role: requirement, metric: undershoot, signal: x, max: 1 %, source: "Table 3 (undershoot <= 1 %)"}
  - {name: steady_state_error_req, role: requirement, metric: steady_state_error, signal: x, max: 0.2 mm,
     source: "Table 3 (steady-state error allowed 0.2 mm)"}
