within EHA.Systems;
model ExternalLoadStepTest "Closed test model (no inputs): 110 N.m external load from t = 0.05 s, then a 20 mm step (-10 mm -> +10 mm) at t = 0.5 s, with the inertia (thesis §4.3, Fig. 90: mean speed 288 mm/s)"
  parameter Real x_init(unit = "m") = -0.01 "initial position and reference before the step: chosen so that the 20 mm step stays clear of the +-20 mm end stops";
  parameter Real h_step(unit = "m") = 0.02 "step height (thesis §4.3)";
  parameter Real t_step(unit = "s") = 0.5 "step time";
  parameter Real T_load_ext(unit = "N.m") = 110 "external torque at the pivot (thesis §4.3; 90 N.m in App. D)";
  parameter Real t_load(unit = "s") = 0.05 "time the external torque is applied";
  output Real x(unit = "m") "LVDT position";
  output Real w(unit = "rad/s") "motor speed";
  output Real p_a(unit = "Pa") "chamber A pressure (gauge)";
  output Real p_b(unit = "Pa") "chamber B pressure (gauge)";
  output Real u_cmd(unit = "V") "speed command";
  output Real v(unit = "m/s") "piston velocity";
  EHA.Systems.ClosedLoopInertiaLoad sys(loadBench(x_start = x_init));
equation
  sys.x_ref = if time >= t_step then x_init + h_step else x_init;
  sys.T_ext = if time >= t_load then T_load_ext else 0;
  x = sys.x;
  w = sys.w;
  p_a = sys.p_a;
  p_b = sys.p_b;
  u_cmd = sys.u_cmd;
  v = sys.loadBench.v;
end ExternalLoadStepTest;
