within EHA.Systems;
model ExternalLoadStepTest "Closed test model (no inputs): 110 N.m external load from t = 0.05 s, then a 20 mm step at t = 0.5 s, with the inertia (thesis §4.3, Fig. 90: mean speed 288 mm/s)"
  output Real x(unit = "m") "LVDT position";
  output Real w(unit = "rad/s") "motor speed";
  output Real p_a(unit = "Pa") "chamber A pressure (gauge)";
  output Real p_b(unit = "Pa") "chamber B pressure (gauge)";
  output Real u_cmd(unit = "V") "speed command";
  output Real v(unit = "m/s") "piston velocity";
  EHA.Systems.ClosedLoopInertiaLoad sys;
equation
  sys.x_ref = if time >= 0.5 then 0.02 else 0;
  sys.T_ext = if time >= 0.05 then 110 else 0;
  x = sys.x;
  w = sys.w;
  p_a = sys.p_a;
  p_b = sys.p_b;
  u_cmd = sys.u_cmd;
  v = sys.loadBench.v;
end ExternalLoadStepTest;
