within EHA.Systems;
model OpenLoop "Open loop: the speed command drives the servo directly (thesis §4.2.1)"
  input Real u_cmd(unit = "V") "speed command, +-10 V = +-3000 rpm";
  input Real T_ext(unit = "N.m") "external torque at the lever pivot (load motor)";
  output Real x(unit = "m") "LVDT position";
  output Real w(unit = "rad/s") "motor speed";
  output Real p_a(unit = "Pa") "chamber A pressure (gauge)";
  output Real p_b(unit = "Pa") "chamber B pressure (gauge)";
  EHA.Servomotor servomotor "servo drive + motor";
  EHA.Hydraulics hydraulics "pump, chambers, inner circuit";
  EHA.LoadBench loadBench "piston, friction, lever, inertia, load";
equation
  servomotor.u_cmd = u_cmd;
  servomotor.T_load = hydraulics.T_pump;
  hydraulics.w = servomotor.w;
  hydraulics.x = loadBench.x;
  hydraulics.v = loadBench.v;
  loadBench.F_hyd = hydraulics.F_hyd;
  loadBench.T_ext = T_ext;
  x = loadBench.x_lvdt;
  w = servomotor.w;
  p_a = hydraulics.p_a;
  p_b = hydraulics.p_b;
end OpenLoop;
