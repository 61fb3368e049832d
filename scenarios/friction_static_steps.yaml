name: friction_static_steps
about: >-
  Static friction test, thesis §4.1.1 (Fig. 58, 59): open-loop speed steps of 1 to 10 V
  (0.034-0.346 m/s) into the servo drive, each one forward then reverse over 30 mm of
  stroke (from -15 mm; 20 ms pauses), the actuator alone. The friction force at constant
  speed is the load-pressure force A (p_a - p_b) (Eq. 4.1, no acceleration on the
  plateau), averaged over the second half of each step. The command sequence is
  data/friction_steps.csv; checks at 1, 5 and 10 V.
system: open_loop
parameters:
  LoadBench.J_load: 0 kg.m2
  LoadBench.x_start: -15 mm
inputs:
  Servomotor.u_cmd: {signal: table, file: data/friction_steps.csv, column: u_cmd}
  LoadBench.T_ext: 0 N.m
master: {algorithm: gauss-seidel, step: 0.1 ms, order: 2}
stop_time: 5.504 s
record: [Hydraulics.F_hyd, LoadBench.F_fric]
checks:
  - {name: friction_1V_fwd, role: held-out, metric: mean, signal: Hydraulics.F_hyd, window: [0.4523 s, 0.8413 s],
     near: 14.9 N, tol: 10 %,
     source: "thesis §4.1.1, Fig. 58 (static friction, forward mean 14.9 N, standard deviation 4.8 N)",
     known_miss: {reason: "the model uses the thesis model's F_bk = 39.6 N for both directions (§4.1.1) plus
       K_vp v; the measured means (14.9 N forward, 10.6 N reverse) would be the
       friction_asymmetric effect (docs/modelica.md), off in the nominal model",
       value: 40.98 N, margin: 2 %}}
     # 10 % (issue 4's tolerance for a measured figure); tighter than the rig's own
     # spread (forward mean 14.9 N with a standard deviation of 4.8 N over the steps,
     # Fig. 58): the model's 41-54 N misses either way.  Not quite like for like: the
     # thesis takes the peak force while the piston is still at zero velocity; the model's
     # friction law is smooth (no stiction state), so it compares the force during the
     # move, the level the thesis model's F_bk + K_vp v stands for
  - {name: friction_law_1V_fwd, role: read-back, metric: mean, signal: Hydraulics.F_hyd, window: [0.4523 s, 0.8413 s],
     near: 41.0 N, tol: 10 %,
     source: "thesis Eq. 3.7 with F_bk = 39.6 N, K_vp = 40 N.s/m (§4.1.1) at 35 mm/s"}
  - {name: speed_1V, role: read-back, metric: mean, signal: LoadBench.v, window: [0.4523 s, 0.8413 s],
     near: 34.7 mm/s, tol: 5 %,
     source: "thesis §4.1.1 (speed steps 1-10 V = 0.034-0.346 m/s)"}
  - {name: friction_1V_rev, role: held-out, metric: mean, signal: Hydraulics.F_hyd, window: [1.3368 s, 1.7259 s],
     near: -10.6 N, tol: 10 %,
     source: "thesis §4.1.1, Fig. 59 (static friction, reverse mean 10.6 N)",
     known_miss: {reason: "the model uses the thesis model's F_bk = 39.6 N for both directions (§4.1.1) plus
       K_vp v; the measured means (14.9 N forward, 10.6 N reverse) would be the
       friction_asymmetric effect (docs/modelica.md), off in the nominal model",
       value: -40.98 N, margin: 2 %}}
     # 10 % (issue 4's tolerance for a measured figure); tighter than the rig's own
     # spread (forward mean 14.9 N with a standard deviation of 4.8 N over the steps,
     # Fig. 58): the model's 41-54 N misses either way.  Not quite like for like: the
     # thesis takes the peak force while the piston is still at zero velocity; the model's
     # friction law is smooth (no stiction state), so it compares the force during the
     # move, the level the thesis model's F_bk + K_vp v stands for
  - {name: friction_law_1V_rev, role: read-back, metric: mean, signal: Hydraulics.F_hyd, window: [1.3368 s, 1.7259 s],
     near: -41.0 N, tol: 10 %,
     source: "thesis Eq. 3.7 with F_bk = 39.6 N, K_vp = 40 N.s/m (§4.1.1) at 35 mm/s"}
  - {name: friction_5V_fwd, role: held-out, metric: mean, signal: Hydraulics.F_hyd, window: [3.8688 s, 3.9466 s],
     near: 14.9 N, tol: 10 %,
     source: "thesis §4.1.1, Fig. 58 (static friction, forward mean 14.9 N, standard deviation 4.8 N)",
     known_miss: {reason: "the model uses the thesis model's F_bk = 39.6 N for both directions (§4.1.1) plus
       K_vp v; the measured means (14.9 N forward, 10.6 N reverse) would be the
       friction_asymmetric effect (docs/modelica.md), off in the nominal model",
       value: 46.52 N, margin: 2 %}}
     # 10 % (issue 4's tolerance for a measured figure); tighter than the rig's own
     # spread (forward mean 14.9 N with a standard deviation of 4.8 N over the steps,
     # Fig. 58): the model's 41-54 N misses either way.  Not quite like for like: the
     # thesis takes the peak force while the piston is still at zero velocity; the model's
     # friction law is smooth (no stiction state), so it compares the force during the
     # move, the level the thesis model's F_bk + K_vp v stands for
  - {name: friction_law_5V_fwd, role: read-back, metric: mean, signal: Hydraulics.F_hyd, window: [3.8688 s, 3.9466 s],
     near: 46.5 N, tol: 10 %,
     source: "thesis Eq. 3.7 with F_bk = 39.6 N, K_vp = 40 N.s/m (§4.1.1) at 174 mm/s"}
  - {name: speed_5V, role: read-back, metric: mean, signal: LoadBench.v, window: [3.8688 s, 3.9466 s],
     near: 173.5 mm/s, tol: 5 %,
     source: "thesis §4.1.1 (speed steps 1-10 V = 0.034-0.346 m/s)"}
  - {name: friction_5V_rev, role: held-out, metric: mean, signal: Hydraulics.F_hyd, window: [4.0617 s, 4.1395 s],
     near: -10.6 N, tol: 10 %,
     source: "thesis §4.1.1, Fig. 59 (static friction, reverse mean 10.6 N)",
     known_miss: {reason: "the model uses the thesis model's F_bk = 39.6 N for both directions (§4.1.1) plus
       K_vp v; the measured means (14.9 N forward, 10.6 N reverse) would be the
       friction_asymmetric effect (docs/modelica.md), off in the nominal model",
       value: -46.52 N, margin: 2 %}}
     # 10 % (issue 4's tolerance for a measured figure); tighter than the rig's own
     # spread (forward mean 14.9 N with a standard deviation of 4.8 N over the steps,
     # Fig. 58): the model's 41-54 N misses either way.  Not quite like for like: the
     # thesis takes the peak force while the piston is still at zero velocity; the model's
     # friction law is smooth (no stiction state), so it compares the force during the
     # move, the level the thesis model's F_bk + K_vp v stands for
  - {name: friction_law_5V_rev, role: read-back, metric: mean, signal: Hydraulics.F_hyd, window: [4.0617 s, 4.1395 s],
     near: -46.5 N, tol: 10 %,
     source: "thesis Eq. 3.7 with F_bk = 39.6 N, K_vp = 40 N.s/m (§4.1.1) at 174 mm/s"}
  - {name: friction_10V_fwd, role: held-out, metric: mean, signal: Hydraulics.F_hyd, window: [5.3148 s, 5.3537 s],
     near: 14.9 N, tol: 10 %,
     source: "thesis §4.1.1, Fig. 58 (static friction, forward mean 14.9 N, standard deviation 4.8 N)",
     known_miss: {reason: "the model uses the thesis model's F_bk = 39.6 N for both directions (§4.1.1) plus
       K_vp v; the measured means (14.9 N forward, 10.6 N reverse) would be the
       friction_asymmetric effect (docs/modelica.md), off in the nominal model",
       value: 53.71 N, margin: 2 %}}
     # 10 % (issue 4's tolerance for a measured figure); tighter than the rig's own
     # spread (forward mean 14.9 N with a standard deviation of 4.8 N over the steps,
     # Fig. 58): the model's 41-54 N misses either way.  Not quite like for like: the
     # thesis takes the peak force while the piston is still at zero velocity; the model's
     # friction law is smooth (no stiction state), so it compares the force during the
     # move, the level the thesis model's F_bk + K_vp v stands for
  - {name: friction_law_10V_fwd, role: read-back, metric: mean, signal: Hydraulics.F_hyd, window: [5.3148 s, 5.3537 s],
     near: 53.5 N, tol: 10 %,
     source: "thesis Eq. 3.7 with F_bk = 39.6 N, K_vp = 40 N.s/m (§4.1.1) at 347 mm/s"}
  - {name: speed_10V, role: read-back, metric: mean, signal: LoadBench.v, window: [5.3148 s, 5.3537 s],
     near: 347.0 mm/s, tol: 3 %,
     source: "thesis §4.1.1 (speed steps 1-10 V = 0.034-0.346 m/s)",
     known_miss: {reason: "each 10 V step lasts 86 ms (30 mm); the drive model's back-calculation anti-windup winds
       the speed integrator down while the current is limited during the acceleration, and the
       speed then recovers with the 43 ms integral time, so the mean over the second half of
       the step is 319 mm/s, 8 % below D x 3000 rpm / A (313 mm/s with the drive before
       2026-12-24); with clamping (Servomotor.aw_clamp_w = 1) the drive overshoots 3000 rpm
       (see open_loop_square_alone_10V::motor_speed)",
       value: 319 mm/s, margin: 2 %}}
  - {name: friction_10V_rev, role: held-out, metric: mean, signal: Hydraulics.F_hyd, window: [5.4213 s, 5.4602 s],
     near: -10.6 N, tol: 10 %,
     source: "thesis §4.1.1, Fig. 59 (static friction, reverse mean 10.6 N)",
     known_miss: {reason: "the model uses the thesis model's F_bk = 39.6 N for both directions (§4.1.1) plus
       K_vp v; the measured means (14.9 N forward, 10.6 N reverse) would be the
       friction_asymmetric effect (docs/modelica.md), off in the nominal model",
       value: -53.73 N, margin: 2 %}}
     # 10 % (issue 4's tolerance for a measured figure); tighter than the rig's own
     # spread (forward mean 14.9 N with a standard deviation of 4.8 N over the steps,
     # Fig. 58): the model's 41-54 N misses either way.  Not quite like for like: the
     # thesis takes the peak force while the piston is still at zero velocity; the model's
     # friction law is smooth (no stiction state), so it compares the force during the
     # move, the level the thesis model's F_bk + K_vp v stands for
  - {name: friction_law_10V_rev, role: read-back, metric: mean, signal: Hydraulics.F_hyd, window: [5.4213 s, 5.4602 s],
     near: -53.5 N, tol: 10 %,
     source: "thesis Eq. 3.7 with F_bk = 39.6 N, K_vp = 40 N.s/m (§4.1.1) at 347 mm/s"}
  - {name: stroke, role: read-back, metric: abs_max, signal: LoadBench.x, max: 20 mm, source: "Table 2 (stroke ±20 mm)"}
