within EHA.Systems;
model StepAloneTest "Closed test model (no inputs): 20 mm step at t = 0.05 s, actuator alone (thesis §4.2.2.1)"
  output Real x(unit = "m") "LVDT position";
  output Real w(unit = "rad/s") "motor speed";
  output Real p_a(unit = "Pa") "chamber A pressure (gauge)";
  output Real p_b(unit = "Pa") "chamber B pressure (gauge)";
  output Real u_cmd(unit = "V") "speed command";
  output Real v(unit = "m/s") "piston velocity";
  EHA.Systems.ClosedLoopAlone sys;
equation
  sys.x_ref = if time >= 0.05 then 0.02 else 0;
  sys.T_ext = 0;
  x = sys.x;
  w = sys.w;
  p_a = sys.p_a;
  p_b = sys.p_b;
  u_cmd = sys.u_cmd;
  v = sys.loadBench.v;
end StepAloneTest;
