within EHA.Systems;
model PumpTestBench "Pump characterisation bench (thesis §4.1.2, Fig. 64): servo drive + gear pump (the EHA's Servomotor and Hydraulics), cylinder blocked, proportional relief valves as the load"
  // Same components as the actuator: EHA.Servomotor drives EHA.Hydraulics.  The
  // cylinder is blocked (x = 0, so each chamber is a fixed volume V_dead + A x0 that
  // stands for the bench's lines and valve block), and the load is the pair of
  // proportional pressure-relief valves of PumpTestBenchLoad between the pump ports.
  // Their flow enters Hydraulics through its piston-flow term: A v is the flow that
  // leaves chamber A and enters chamber B, so v = Q_load/A with x = 0 is exactly a
  // valve from port A to port B.  The inlet side is held near the accumulator pressure
  // by the inner circuit's check valves (the thesis's pressurised reservoir); the
  // manual 210 bar relief valves of Hydraulics stay as the safety valves.
  // Inputs: u_cmd (drive speed command, +-10 V = +-3000 rpm; in the scenarios
  // Servomotor.u_cmd) and p_set (valve setting; PumpBench.p_set).  p_set = 0 leaves
  // the pump practically unloaded (servomotor tests, thesis §4.1.3).
  input Real u_cmd(unit = "V") "speed command of the drive, +-10 V = +-3000 rpm";
  input Real p_set(unit = "Pa") "proportional relief-valve setting";
  output Real w(unit = "rad/s") "pump speed";
  output Real p_a(unit = "Pa") "port A pressure (gauge)";
  output Real p_b(unit = "Pa") "port B pressure (gauge)";
  output Real Q_out(unit = "m3/s") "outlet flow";
  EHA.Servomotor servomotor "servo drive + motor";
  EHA.Hydraulics hydraulics "gear pump with its inner circuit; chambers = fixed line volumes";
  EHA.Systems.PumpTestBenchLoad pumpBench "proportional relief valves and instruments";
equation
  servomotor.u_cmd = u_cmd;
  servomotor.T_load = hydraulics.T_pump;
  hydraulics.w = servomotor.w;
  hydraulics.x = 0;
  hydraulics.v = pumpBench.Q_load/hydraulics.A;
  pumpBench.p_set = p_set;
  pumpBench.p_a = hydraulics.p_a;
  pumpBench.p_b = hydraulics.p_b;
  pumpBench.w = servomotor.w;
  pumpBench.Q_ext = hydraulics.Q_leak_ext;
  pumpBench.p_cdr = hydraulics.p_cdr;
  w = servomotor.w;
  p_a = hydraulics.p_a;
  p_b = hydraulics.p_b;
  Q_out = pumpBench.Q_out;
end PumpTestBench;
