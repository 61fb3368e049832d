within EHA;
model Hydraulics "Gear pump, cylinder chambers, inner low-pressure circuit, relief valves (Eq. 3.3-3.12, 3.16)"
  // Sign conventions: w > 0 pumps oil from chamber B into chamber A; x > 0 enlarges
  // chamber A; all pressures are GAUGE pressures [Pa].
  //   pump (Eq. 3.3/3.4, port 1 = A, port 2 = B, written on port pressures so that
  //   the signs hold in all four quadrants):
  //     Q_a = eta_vol D w - K_ilp (p_a - p_b) - K_elp (p_a - p_cdr)   flow from the pump into A
  //     Q_b = eta_vol D w - K_ilp (p_a - p_b) + K_elp (p_b - p_cdr)   flow from B into the pump
  //     eta_vol: the measured flows' deviation from the catalogue's (§4.1.2.3, ~1.4 %)
  //     that Table 7's leakage does not hold; the torque acts on the catalogue D
  //     K_ilp = Table 7 (|w|, |p_a - p_b|), bilinear, clamped
  //   chambers (Eq. 3.5/3.6, volumes V_dead + A (x0 +- x), Eq. 3.12: no line losses):
  //     V_a/beta_a dp_a/dt =  Q_a + Q_cv_a - Q_rv - Q_ilc - A v
  //     V_b/beta_b dp_b/dt = -Q_b + Q_cv_b + Q_rv + Q_ilc + A v
  //   inner circuit (Eq. 3.9-3.11): check valves accumulator -> A and -> B,
  //     Q_cv = k_cv max(p_acc - p - p_cv, 0)   (continuous form, see k_cv);
  //   case drain -> accumulator through a check valve (Eq. 3.11), see p_cdr below;
  //   relief valves (§3.4): two unidirectional valves between the lines, 210 bar;
  //   shaft torque (Eq. 3.16): T_pump = D (p_a - p_b)/eta_mech.
  // Effects hosted here (see EHA.Effects): entrained_air, pump_low_speed_leakage,
  // accumulator_dynamics, cylinder_leakage.
  parameter Real A(unit = "m2", min = 0) = 620e-6 "effective piston area, both sides (§3.4: bore 32.4 mm, rod 14 mm)";
  parameter Real D(unit = "m3/rad", min = 0) = 6.843662552951501e-7 "pump displacement 4.3 cm3/rev (§3.4, Parker 3309219025) = 4.3e-6/(2 pi) m3/rad";
  parameter Real beta(unit = "Pa", min = 0) = 1087e6 "oil bulk modulus, MIL-PRF-5606H at 15 degC (§3.4)"
    annotation(__EHA_uncertain(lower = 0.75e9, upper = 1.5e9, scale = "log",
      reason = "1087 MPa is the oil's data-sheet value at 15 degC (§3.4); temperature (15..40 degC), pressure and dissolved air move the effective value by about -30 %/+40 %; a lower, pressure-dependent modulus is the effect entrained_air, beyond this spread"));
  parameter Real x0(unit = "m", min = 0) = 0.02 "piston position from the end of chamber A at x = 0: mid stroke of +-20 mm (Eq. 3.5, Table 2)";
  parameter Real V_dead(unit = "m3", min = 0) = 4e-6 "dead volume per chamber (ports, manifold, pump): chosen (unknown in thesis), gives the oil-column stiffness 2 beta A^2/V = 5.1e7 N/m at mid stroke quoted in design.md"
    annotation(__EHA_uncertain(lower = 1e-6, upper = 20e-6, scale = "log",
      reason = "unknown in the thesis: 1..20 ml per chamber (ports, manifold, pump; the swept volume is 12 ml per side)"));
  parameter Real V_min(unit = "m3", min = 0) = 4e-7 "chosen: lower bound of a chamber volume (guard only, reached only far beyond the end stops)";
  parameter Real eta_vol(unit = "1", min = 0, max = 1.1) = 1 "displacement flow / catalogue displacement flow, beyond Table 7's leakage: chosen 1 (the thesis measured about 1.4 % deviation between catalogue and test flows, §4.1.2.3)"
    annotation(__EHA_uncertain(lower = 0.97, upper = 1.03, scale = "linear",
      reason = "the pump's delivered flow deviated about 1.4 % from the catalogue's in the thesis's tests (§4.1.2.3, Fig. 73), direction not stated: +-3 % covers it twice; a speed-dependent loss at low speed is the effect pump_low_speed_leakage"));
  parameter Real K_elp(unit = "m3/(s.Pa)") = 2.5e-13 "pump external leakage coefficient (§4.1.2.3)";
  parameter Real K_ilp_w[15](each unit = "rad/s") = {0, 5.236, 15.708, 20.944, 33.511, 41.889, 67.026, 100.541, 134.056, 167.571, 201.086, 234.601, 268.116, 301.631, 335.1459} "Table 7: pump speed grid";
  parameter Real K_ilp_dp[6](each unit = "Pa") = {0, 1.5e6, 7e6, 11.5e6, 16e6, 18e6} "Table 7: pressure-difference grid";
  parameter Real K_ilp_table[15, 6](each unit = "m3/(s.Pa)") = {
    {2.6e-12, 2.6e-12, 5.1e-13, 3.2e-13, 2.2e-13, 2.24e-13},
    {2.6e-12, 2.6e-12, 5.1e-13, 3.2e-13, 2.2e-13, 2.24e-13},
    {2.07e-12, 2.07e-12, 1.54e-12, 9.4e-13, 6.7e-13, 6.72e-13},
    {1.9e-12, 1.9e-12, 2.05e-12, 1.25e-12, 8.96e-13, 8.96e-13},
    {1.75e-12, 1.75e-12, 1.54e-12, 2e-12, 1.4e-12, 1.43e-12},
    {1.57e-12, 1.57e-12, 6.3e-13, 2.49e-12, 1.79e-12, 1.79e-12},
    {2.09e-12, 2.09e-12, 1.4e-13, 1.09e-12, 1.75e-12, 1.4e-12},
    {1e-12, 1e-12, 1.4e-13, 2.6e-13, 1.46e-12, 1.3e-12},
    {5.5e-13, 5.5e-13, 1.4e-13, 1.5e-12, 1.4e-12, 1.27e-12},
    {9.8e-13, 9.8e-13, 1.4e-13, 1.6e-12, 1.39e-12, 1.28e-12},
    {1.18e-12, 1.18e-12, 7.4e-13, 1.6e-12, 1.38e-12, 1.24e-12},
    {1.94e-12, 1.94e-12, 1.85e-12, 1.74e-12, 1.55e-12, 1.32e-12},
    {1.55e-12, 1.55e-12, 1.33e-12, 1.72e-12, 1.36e-12, 1.29e-12},
    {1.85e-12, 1.85e-12, 1.35e-12, 1.79e-12, 1.44e-12, 1.26e-12},
    {1.85e-12, 1.85e-12, 1.35e-12, 1.79e-12, 1.44e-12, 1.26e-12}} "Table 7: pump internal leakage K_ilp(w, dp)";
  parameter Real p_acc0(unit = "Pa") = 3.5e5 "accumulator pressure, gauge: gas charge 3.5 bar, modelled as a constant source (§3.3.3, §3.4)"
    annotation(__EHA_uncertain(lower = 2.5e5, upper = 4.5e5, scale = "linear",
      reason = "gas pre-charge 3.5 bar (§3.4) as set on the rig: +-1 bar for the charge gauge, temperature and the oil in the bladder; a pressure that varies with the oil drawn is the effect accumulator_dynamics"));
  parameter Real p_cv(unit = "Pa", min = 0) = 0.3e5 "check-valve cracking pressure 0.3 bar (§3.4, Parker CVP081P)";
  parameter Real k_cv(unit = "m3/(s.Pa)") = 2.753623188405797e-9 "check-valve conductance: 2.6 bar at 38 l/min (§3.4); with the continuous law k_cv*(dp - p_cv) the data-sheet point gives 38 l/min/(2.6 - 0.3) bar (chosen: no flow jump at cracking, unlike Eq. 3.9)";
  parameter Real p_relief(unit = "Pa", min = 0) = 210e5 "relief-valve setting 210 bar (§3.4, Parker RAH081)";
  parameter Real k_relief(unit = "m3/(s.Pa)") = 2e-10 "relief-valve conductance above the setting: chosen (full pump flow 12.9 l/min at ~11 bar override)";
  parameter Real eta_mech(unit = "1", min = 0, max = 1) = 0.9 "pump mechanical efficiency (Eq. 3.16): chosen, typical external gear pump 0.85-0.92 (unknown in thesis)"
    annotation(__EHA_uncertain(lower = 0.75, upper = 0.95, scale = "linear",
      reason = "unknown in the thesis (Eq. 3.16): typical external gear pump 0.75..0.95"));
  parameter Real p_atm(unit = "Pa", min = 0) = 101325 "ambient pressure, for absolute pressures (gas laws of the effects)";
  // --- effect entrained_air: free air lowers and makes pressure-dependent the bulk modulus ---
  parameter Real entrained_air_fraction(unit = "1", min = 0, max = 1) = 0 "effect entrained_air: free-air volume fraction at entrained_air_p_ref (0 = nominal)";
  parameter Real entrained_air_p_ref(unit = "Pa", min = 0) = 101325 "effect entrained_air: absolute pressure at which the fraction is given";
  parameter Real entrained_air_kappa(unit = "1", min = 1) = 1.4 "effect entrained_air: polytropic exponent of the air (1 isothermal ... 1.4 adiabatic)";
  parameter Real entrained_air_p_min(unit = "Pa", min = 0) = 1e4 "effect entrained_air: guard, minimum absolute pressure in the gas law";
  // --- effect pump_low_speed_leakage: extra internal leakage at low speed and high pressure ---
  parameter Real pump_low_speed_leakage_K(unit = "m3/(s.Pa)", min = 0) = 0 "effect pump_low_speed_leakage: extra K_ilp at w = 0 and |dp| = pump_low_speed_leakage_p (0 = nominal)";
  parameter Real pump_low_speed_leakage_w(unit = "rad/s", min = 0) = 26.17993877991494 "effect pump_low_speed_leakage: speed scale of the exponential decay (250 rpm: the dead band at 115 bar, §4.1.2)";
  parameter Real pump_low_speed_leakage_p(unit = "Pa", min = 0) = 11.5e6 "effect pump_low_speed_leakage: pressure scale (115 bar test, §4.1.2)";
  // --- effect accumulator_dynamics: gas-charged accumulator, Eq. 3.8 ---
  parameter Boolean use_accumulator_dynamics = false "effect accumulator_dynamics: gas-law accumulator instead of the constant source (structural)" annotation(Evaluate = true);
  parameter Real accumulator_dynamics_V_g0(unit = "m3", min = 0) = 0.22e-3 "effect accumulator_dynamics: gas volume at p_acc0 (0.57 l bladder - 0.35 l oil, §3.4)";
  parameter Real accumulator_dynamics_kappa(unit = "1", min = 1) = 1.0 "effect accumulator_dynamics: polytropic exponent k of Eq. 3.8 (thesis: 1...1.4; 1 = isothermal as written in §3.3.3)";
  // --- effect cylinder_leakage: cross-piston leakage K_ilc, Eq. 3.5/3.6 ---
  parameter Real cylinder_leakage_K(unit = "m3/(s.Pa)", min = 0) = 0 "effect cylinder_leakage: K_ilc (thesis lumps it into K_ilp, §3.3.2; 0 = nominal)";

  input Real w(unit = "rad/s") "pump speed";
  input Real x(unit = "m") "piston position (0 = mid stroke)";
  input Real v(unit = "m/s") "piston velocity";
  output Real p_a(unit = "Pa", start = p_acc0, fixed = true) "chamber A pressure (gauge)";
  output Real p_b(unit = "Pa", start = p_acc0, fixed = true) "chamber B pressure (gauge)";
  output Real p_acc(unit = "Pa") "accumulator pressure (gauge)";
  output Real F_hyd(unit = "N") "hydraulic force on the piston, A (p_a - p_b)";
  output Real T_pump(unit = "N.m") "pump shaft torque (Eq. 3.16)";
  output Real Q_a(unit = "m3/s") "pump flow into chamber A (Eq. 3.4)";
  output Real Q_b(unit = "m3/s") "pump flow drawn from chamber B (Eq. 3.3)";
  output Real Q_leak_int(unit = "m3/s") "pump internal leakage A -> B, K_ilp (p_a - p_b)";
  output Real Q_leak_ext(unit = "m3/s") "pump external leakage to the case drain (both ports)";

  Real dp(unit = "Pa") "pressure difference across the pump and the piston, p_a - p_b";
  Real K_ilp(unit = "m3/(s.Pa)") "pump internal leakage coefficient in use";
  Real p_cdr(unit = "Pa") "case-drain pressure (gauge)";
  Real Q_cv_a(unit = "m3/s") "check-valve flow accumulator -> A";
  Real Q_cv_b(unit = "m3/s") "check-valve flow accumulator -> B";
  Real Q_rv(unit = "m3/s") "relief-valve flow A -> B (negative: B -> A)";
  Real Q_ilc(unit = "m3/s") "cylinder cross-piston leakage A -> B";
  Real V_a(unit = "m3") "chamber A volume";
  Real V_b(unit = "m3") "chamber B volume";
  Real beta_a(unit = "Pa") "effective bulk modulus in A";
  Real beta_b(unit = "Pa") "effective bulk modulus in B";
  Real pabs_a(unit = "Pa") "absolute pressure in A (guarded)";
  Real pabs_b(unit = "Pa") "absolute pressure in B (guarded)";
  Real V_g(unit = "m3", start = accumulator_dynamics_V_g0, fixed = true) "accumulator gas volume (state only with use_accumulator_dynamics)";
equation
  dp = p_a - p_b;
  // pump internal leakage, Table 7 (+ effect pump_low_speed_leakage)
  K_ilp = EHA.Utilities.interpolate2D(K_ilp_w, K_ilp_dp, K_ilp_table, abs(w), abs(dp))
        + pump_low_speed_leakage_K*exp(-abs(w)/pump_low_speed_leakage_w)*abs(dp)/pump_low_speed_leakage_p;
  Q_leak_int = K_ilp*dp;
  // Case drain (Eq. 3.11), solved algebraically: the pump case volume is tiny, so its
  // pressure is quasi-static.  Mass balance of the case: external leakage in =
  // check-valve flow out, K_elp (p_a + p_b - 2 p_cdr) = k_cv max(p_cdr - p_acc - p_cv, 0).
  // Valve open:   p_cdr = (2 K_elp p_m + k_cv (p_acc + p_cv))/(2 K_elp + k_cv), p_m = (p_a + p_b)/2
  // valve closed: no flow, p_cdr = p_m.  The valve is open exactly when the open
  // solution lies below p_m, so p_cdr = min(p_m, open solution): explicit, continuous,
  // no algebraic loop and no extra stiff state.  Since k_cv >> K_elp, p_cdr stays
  // within ~2 kPa of p_acc + p_cv whenever the lines are loaded (thesis Fig. 72).
  p_cdr = min(0.5*(p_a + p_b), (K_elp*(p_a + p_b) + k_cv*(p_acc + p_cv))/(2*K_elp + k_cv));
  Q_leak_ext = K_elp*(p_a - p_cdr) + K_elp*(p_b - p_cdr);
  // pump port flows, Eq. 3.3/3.4
  Q_a = eta_vol*D*w - Q_leak_int - K_elp*(p_a - p_cdr);
  Q_b = eta_vol*D*w - Q_leak_int + K_elp*(p_b - p_cdr);
  // inner circuit check valves accumulator -> lines, Eq. 3.9/3.10
  Q_cv_a = k_cv*max(p_acc - p_a - p_cv, 0);
  Q_cv_b = k_cv*max(p_acc - p_b - p_cv, 0);
  // cross-port relief valves
  Q_rv = k_relief*(max(dp - p_relief, 0) - max(-dp - p_relief, 0));
  // cylinder leakage (effect cylinder_leakage)
  Q_ilc = cylinder_leakage_K*dp;
  // chambers, Eq. 3.5/3.6 (+ effect entrained_air: 1/beta_eff = 1/beta + eps (p_ref/p)^(1/kappa)/(kappa p))
  V_a = max(V_dead + A*(x0 + x), V_min);
  V_b = max(V_dead + A*(x0 - x), V_min);
  pabs_a = max(p_a + p_atm, entrained_air_p_min);
  pabs_b = max(p_b + p_atm, entrained_air_p_min);
  beta_a = beta/(1 + beta*entrained_air_fraction*(entrained_air_p_ref/pabs_a)^(1/entrained_air_kappa)/(entrained_air_kappa*pabs_a));
  beta_b = beta/(1 + beta*entrained_air_fraction*(entrained_air_p_ref/pabs_b)^(1/entrained_air_kappa)/(entrained_air_kappa*pabs_b));
  V_a/beta_a*der(p_a) = Q_a + Q_cv_a - Q_rv - Q_ilc - A*v;
  V_b/beta_b*der(p_b) = -Q_b + Q_cv_b + Q_rv + Q_ilc + A*v;
  // accumulator (effect accumulator_dynamics, Eq. 3.8): oil in = case drain - check valves
  if use_accumulator_dynamics then
    der(V_g) = -(Q_leak_ext - Q_cv_a - Q_cv_b);
    p_acc = (p_acc0 + p_atm)*(accumulator_dynamics_V_g0/V_g)^accumulator_dynamics_kappa - p_atm;
  else
    V_g = accumulator_dynamics_V_g0;
    p_acc = p_acc0;
  end if;
  // outputs
  F_hyd = A*dp;
  T_pump = D*dp/eta_mech;
end Hydraulics;
