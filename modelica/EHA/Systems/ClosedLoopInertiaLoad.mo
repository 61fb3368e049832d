within EHA.Systems;
model ClosedLoopInertiaLoad "Closed loop with the inertia and the load motor (thesis §4.3): drive T_ext, e.g. 110 N.m"
  // The load motor (Kollmorgen AKM 73Q through a 5:1 gearbox) adds its reflected
  // rotor inertia; its value is not given in the thesis, so J_load stays 0.32 kg.m2
  // (an identification candidate).  The external torque enters through T_ext.
  extends EHA.Systems.ClosedLoop(loadBench(J_load = 0.32));
end ClosedLoopInertiaLoad;
