name: pump_speed3000_pressure_ramp
about: >-
  Pump characterisation at constant speed, thesis §4.1.2.3 (Fig. 72-75): on the pump test
  bench (EHA.Systems.PumpTestBench) the pump runs at 3000 rpm (10 V) and the
  proportional relief valve's setting is ramped up to 200 bar (the thesis applies a
  trapezoid; here 0 -> 200 bar in 40 s from t = 2 s, then held). The catalog flow
  curve the thesis compares with (1.4 % deviation) is not in the text; the checks are
  the maximum flow of Table 6 at low pressure, the constant external leakage
  coefficient and the drive holding 3000 rpm against the 200 bar load torque.
system: monolithic:PumpTestBench
parameters:
  # the pump bench's motor is not the EHA's: a Kollmorgen AKM 73Q with an AKD drive, peak
  # torque 111 N.m (thesis App. B.1); carried on the EHA motor's K_t as its current limit
  # (111 N.m / 0.174 N.m/A = 638 A), so that the drive holds 3000 rpm against 200 bar
  # (15 N.m) as the bench's did.  The EHA's own drive stops at I_max (~50 A, 8.6 N.m).
  Servomotor.I_max: 638 A
inputs:
  Servomotor.u_cmd: 10 V
  PumpBench.p_set: {signal: ramp, start: 2 s, height: 200 bar, duration: 40 s}
master: {step: 1 ms}
stop_time: 50 s
record: [PumpBench.Q_out, PumpBench.dp, PumpBench.K_ilp_meas, PumpBench.K_elp_meas,
         Hydraulics.Q_leak_ext, Servomotor.T_m]
checks:
  - {name: max_flow_low_pressure, role: read-back, metric: mean, signal: PumpBench.Q_out, window: [1.5 s, 2 s],
     near: 12.9 l/min, tol: 3 %,
     source: "thesis Table 6 (Q_max 12.9 l/min at 3000 rpm); §4.1.2.3 (1.4 % from the catalog flow)"}
     # 3 %: the catalog deviation 1.4 % plus the leakage at the low pressure
  - {name: peak_pressure, role: read-back, metric: max, signal: PumpBench.dp, near: 200 bar, tol: 5 %,
     source: "thesis §4.1.2.3 (relief-valve ramp up to 200 bar)"}
  - {name: K_elp_constant_min, role: read-back, metric: min, signal: PumpBench.K_elp_meas, window: [5 s, 50 s],
     min: 2.25e-13 m3/(s.Pa), source: "thesis §4.1.2.3, Fig. 74 (K_elp = 2.5e-13 m3/s/Pa, independent of pressure)"}
  - {name: K_elp_constant_max, role: read-back, metric: max, signal: PumpBench.K_elp_meas, window: [5 s, 50 s],
     max: 2.75e-13 m3/(s.Pa), source: "thesis §4.1.2.3, Fig. 74 (K_elp = 2.5e-13 m3/s/Pa, independent of pressure)"}
  - {name: speed_held_200bar, role: read-back, metric: final_value, signal: Servomotor.w, window: {last: 5 s},
     near: 3000 rpm, tol: 1 %, source: "thesis §4.1.2.3 (the pump rotated at a constant 3000 rpm)"}
  - {name: relief_safety, role: read-back, metric: abs_max, signal: PumpBench.dp, max: 210 bar,
     source: "thesis §3.4 (relief valves at 210 bar)"}
