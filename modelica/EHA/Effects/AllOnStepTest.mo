within EHA.Effects;
model AllOnStepTest "Closed test model (no inputs): 20 mm step (-10 mm -> +10 mm) with the inertia and every effect switched on"
  output Real x(unit = "m") "LVDT position";
  output Real w(unit = "rad/s") "motor speed";
  output Real p_a(unit = "Pa") "chamber A pressure (gauge)";
  output Real p_b(unit = "Pa") "chamber B pressure (gauge)";
  output Real u_cmd(unit = "V") "speed command";
  output Real v(unit = "m/s") "piston velocity";
  EHA.Systems.ClosedLoop sys(
    controller(Kp = 45000),
    loadBench(J_load = 0.32, x_start = -0.01,
      friction_asymmetric_fwd = 0.376, friction_asymmetric_rev = 0.268, friction_asymmetric_coulomb = 0.7,
      use_structural_compliance = true, structural_compliance_k = 1e7, structural_compliance_d = 2e3),
    hydraulics(entrained_air_fraction = 0.002, pump_low_speed_leakage_K = 2e-12,
      use_accumulator_dynamics = true, cylinder_leakage_K = 1e-13),
    servomotor(use_drive_delay = true, drive_delay_tau = 1e-3, torque_limit_fraction = 0.8));
equation
  sys.x_ref = if time >= 0.05 then 0.01 else -0.01;
  sys.T_ext = 0;
  x = sys.x;
  w = sys.w;
  p_a = sys.p_a;
  p_b = sys.p_b;
  u_cmd = sys.u_cmd;
  v = sys.loadBench.v;
end AllOnStepTest;
