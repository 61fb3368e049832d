within EHA.Systems;
model OpenLoopSquareTest "Closed test model (no inputs): open loop, +-3 V (900 rpm) square wave at 4 Hz, actuator alone (thesis §4.2.1.1, Fig. 79)"
  output Real x(unit = "m") "LVDT position";
  output Real w(unit = "rad/s") "motor speed";
  output Real p_a(unit = "Pa") "chamber A pressure (gauge)";
  output Real p_b(unit = "Pa") "chamber B pressure (gauge)";
  output Real v(unit = "m/s") "piston velocity";
  parameter Real f_sq(unit = "Hz") = 4 "square-wave frequency (§4.2.1)";
  parameter Real u_sq(unit = "V") = 3 "square-wave amplitude (§4.2.1.1)";
  EHA.Systems.OpenLoop sys;
equation
  sys.u_cmd = if sin(2*3.141592653589793*f_sq*time) >= 0 then u_sq else -u_sq;
  sys.T_ext = 0;
  x = sys.x;
  w = sys.w;
  p_a = sys.p_a;
  p_b = sys.p_b;
  v = sys.loadBench.v;
end OpenLoopSquareTest;
