name: pump_dp115_ccw
about: >-
  Pump characterisation at constant pressure, thesis §4.1.2.2 (Fig. 66, 67): on the pump
  test bench (EHA.Systems.PumpTestBench: the EHA's servo drive and gear pump, cylinder
  blocked, a proportional relief valve set to 115 bar across the pump as the load) the
  speed is ramped from 0 to 3000 rpm in 95 s (0 -> -10 V of drive command), counter-clockwise
  (w < 0, port B is the outlet). The full 95 s ramp is simulated (about 2 s of run
  time). The flow meter reads the flow through the valve (PumpBench.Q_out); the dead band
  is the speed below which no flow leaves the pump (threshold 0.13 l/min = 1 % of the
  12.9 l/min maximum flow).
system: monolithic:PumpTestBench
parameters:
  # the pump bench's motor is not the EHA's: a Kollmorgen AKM 73Q with an AKD drive, peak
  # torque 111 N.m (thesis App. B.1); carried on the EHA motor's K_t as its current limit
  # (111 N.m / 0.174 N.m/A = 638 A), so that the drive holds 3000 rpm against 200 bar
  # (15 N.m) as the bench's did.  The EHA's own drive stops at I_max (~50 A, 8.6 N.m).
  Servomotor.I_max: 638 A
inputs:
  Servomotor.u_cmd: {signal: ramp, height: -10 V, duration: 95 s}
  PumpBench.p_set: 115 bar
master: {step: 1 ms}
stop_time: 95 s
record: [PumpBench.Q_out, PumpBench.dp, PumpBench.K_ilp_meas, PumpBench.K_elp_meas,
         Hydraulics.Q_leak_ext, Hydraulics.Q_leak_int]
checks:
  - {name: dead_band, role: held-out, metric: dead_band, signal: PumpBench.Q_out, speed: Servomotor.w,
     threshold: 0.13 l/min, direction: negative, near: 250 rpm, tol: 10 %,
     source: "thesis §4.1.2.2, Fig. 67 (no-flow region about ±250 rpm at 115 bar)",
     known_miss: {reason: "the model's pump leakage is the thesis's Table 7 map: its 115 bar column
       gives K_ilp = 2.0e-12 and 2.49e-12 m3/(s.Pa) at 320 and 400 rpm, i.e. a leakage flow
       K_ilp x 115 bar equal to the displacement flow D w up to about 400 rpm, so the
       model's no-flow region at 115 bar reaches about 430 rpm; none of the identified
       parameters acts on it (the thesis: the leakage coefficients do not represent the
       real leakage at low speed and high pressure, ch. 5)",
       value: 436 rpm, margin: 2 %}}
     # 10 %: the figure is read from a plot ("about")
  - {name: set_pressure, role: read-back, metric: mean, signal: PumpBench.dp, window: [40 s, 95 s],
     near: -115 bar, tol: 5 %, source: "thesis §4.1.2.2 (pressure difference set to 115 bar; B is the outlet: p_a - p_b < 0)"}
     # 5 %: the thesis's valves do not hold the set pressure exactly either (Fig. 71)
  - {name: K_elp_constant_min, role: read-back, metric: min, signal: PumpBench.K_elp_meas, window: [20 s, 95 s],
     min: 2.25e-13 m3/(s.Pa), source: "thesis §4.1.2.3, Fig. 70 (K_elp = 2.5e-13 m3/s/Pa, constant)"}
  - {name: K_elp_constant_max, role: read-back, metric: max, signal: PumpBench.K_elp_meas, window: [20 s, 95 s],
     max: 2.75e-13 m3/(s.Pa), source: "thesis §4.1.2.3, Fig. 70 (K_elp = 2.5e-13 m3/s/Pa, constant)"}
     # ±10 % of the thesis's mean value
  - {name: K_ilp_3000rpm, role: read-back, metric: final_value, signal: PumpBench.K_ilp_meas, window: {last: 5 s},
     near: 1.79e-12 m3/(s.Pa), tol: 10 %,
     source: "thesis Table 7 (K_ilp at 301-335 rad/s, 115 bar) by Eq. 4.2 on the bench"}
  - {name: relief_safety, role: read-back, metric: abs_max, signal: PumpBench.dp, max: 210 bar,
     source: "thesis §3.4 (relief valves at 210 bar)"}
