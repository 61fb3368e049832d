within EHA.Systems;
model NoLoadSpeedTest "Closed test model (no inputs): open loop, 10 V (3000 rpm) from t = 0.01 s, actuator alone from x = -18 mm; no-load speed ~ D w/A = 0.347 m/s (Table 6)"
  output Real x(unit = "m") "LVDT position";
  output Real w(unit = "rad/s") "motor speed";
  output Real p_a(unit = "Pa") "chamber A pressure (gauge)";
  output Real p_b(unit = "Pa") "chamber B pressure (gauge)";
  output Real v(unit = "m/s") "piston velocity";
  EHA.Systems.OpenLoop sys(loadBench(x_start = -0.018));
equation
  sys.u_cmd = if time >= 0.01 then 10 else 0;
  sys.T_ext = 0;
  x = sys.x;
  w = sys.w;
  p_a = sys.p_a;
  p_b = sys.p_b;
  v = sys.loadBench.v;
end NoLoadSpeedTest;
