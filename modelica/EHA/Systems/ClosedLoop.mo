within EHA.Systems;
model ClosedLoop "Closed position loop: Controller + Servomotor + Hydraulics + LoadBench (actuator alone by default)"
  input Real x_ref(unit = "m") "position reference";
  input Real T_ext(unit = "N.m") "external torque at the lever pivot (load motor)";
  output Real x(unit = "m") "LVDT position";
  output Real w(unit = "rad/s") "motor speed";
  output Real p_a(unit = "Pa") "chamber A pressure (gauge)";
  output Real p_b(unit = "Pa") "chamber B pressure (gauge)";
  output Real u_cmd(unit = "V") "speed command";
  EHA.Controller controller "discrete position controller, 1 kHz";
  EHA.Servomotor servomotor "servo drive + motor";
  EHA.Hydraulics hydraulics "pump, chambers, inner circuit";
  EHA.LoadBench loadBench "piston, friction, lever, inertia, load";
equation
  controller.x_ref = x_ref;
  controller.x_meas = loadBench.x_lvdt;
  servomotor.u_cmd = controller.u_cmd;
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
  u_cmd = controller.u_cmd;
end ClosedLoop;
