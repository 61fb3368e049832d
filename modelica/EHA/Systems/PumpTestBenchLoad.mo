within EHA.Systems;
model PumpTestBenchLoad "Load and instruments of the pump test bench (thesis §4.1.2.1, Fig. 64): proportional pressure-relief valves across the pump ports, flow meter, Eq. 4.2/4.3"
  // Two unidirectional proportional pressure-relief valves (Walvoil MP10X, App. B),
  // one per direction of rotation, between the pump outlet and the (pressurised) inlet
  // side:  Q_load = k_prv (max(dp - p_set, 0) - max(-dp - p_set, 0)),  dp = p_a - p_b.
  // The instruments evaluate the thesis's identification formulas on the model:
  //   Eq. 4.2  K_ilp = (D |w| - Q_out - Q_ext)/|dp|     (flow meter Q_out, drain meter Q_ext)
  //   Eq. 4.3  K_elp = Q_ext/((p_a - p_cdr) + (p_b - p_cdr))
  // (pressure differences below dp_min are guarded, the coefficients are meaningless there).
  parameter Real k_prv(unit = "m3/(s.Pa)") = 2.15e-9 "proportional relief-valve conductance above its setting: chosen (full pump flow 12.9 l/min at 1 bar override; the thesis notes the valve does not hold the set pressure as the flow increases, Fig. 71)";
  parameter Real D(unit = "m3/rad") = 6.843662552951501e-7 "pump displacement 4.3 cm3/rev (§3.4), for Eq. 4.2";
  parameter Real dp_min(unit = "Pa") = 1e5 "guard of the denominators of Eq. 4.2/4.3: chosen, 1 bar";
  input Real p_set(unit = "Pa") "valve setting: the pressure difference across the pump held by the valve";
  input Real p_a(unit = "Pa") "pump port A pressure (gauge)";
  input Real p_b(unit = "Pa") "pump port B pressure (gauge)";
  input Real w(unit = "rad/s") "pump speed";
  input Real Q_ext(unit = "m3/s") "case-drain flow (external leakage)";
  input Real p_cdr(unit = "Pa") "case-drain pressure (gauge)";
  output Real dp(unit = "Pa") "pressure difference across the pump, p_a - p_b";
  output Real Q_load(unit = "m3/s") "flow through the relief valves from A to B";
  output Real Q_out(unit = "m3/s") "outlet flow meter: flow delivered by the pump through the valve, either direction of rotation";
  output Real K_ilp_meas(unit = "m3/(s.Pa)") "internal leakage coefficient by Eq. 4.2";
  output Real K_elp_meas(unit = "m3/(s.Pa)") "external leakage coefficient by Eq. 4.3";
equation
  dp = p_a - p_b;
  Q_load = k_prv*(max(dp - p_set, 0) - max(-dp - p_set, 0));
  Q_out = abs(Q_load);
  K_ilp_meas = (D*abs(w) - Q_out - Q_ext)/max(abs(dp), dp_min);
  K_elp_meas = Q_ext/max(p_a + p_b - 2*p_cdr, dp_min);
end PumpTestBenchLoad;
