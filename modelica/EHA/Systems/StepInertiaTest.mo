within EHA.Systems;
model StepInertiaTest "Closed test model (no inputs): 20 mm step (-10 mm -> +10 mm) at t = 0.05 s with the 0.32 kg.m2 inertia, K_p = 45000 (thesis §4.2.2.2, Fig. 85: rise 60 ms, peak speed 336 mm/s)"
  parameter Real x_init(unit = "m") = -0.01 "initial position and reference before the step: chosen so that the 20 mm step stays clear of the +-20 mm end stops";
  parameter Real h_step(unit = "m") = 0.02 "step height (thesis §4.2.2)";
  parameter Real t_step(unit = "s") = 0.05 "step time";
  output Real x(unit = "m") "LVDT position";
  output Real w(unit = "rad/s") "motor speed";
  output Real p_a(unit = "Pa") "chamber A pressure (gauge)";
  output Real p_b(unit = "Pa") "chamber B pressure (gauge)";
  output Real u_cmd(unit = "V") "speed command";
  output Real v(unit = "m/s") "piston velocity";
  EHA.Systems.ClosedLoopInertia sys(loadBench(x_start = x_init));
equation
  sys.x_ref = if time >= t_step then x_init + h_step else x_init;
  sys.T_ext = 0;
  x = sys.x;
  w = sys.w;
  p_a = sys.p_a;
  p_b = sys.p_b;
  u_cmd = sys.u_cmd;
  v = sys.loadBench.v;
end StepInertiaTest;
