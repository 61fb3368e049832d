within EHA.Systems;
model ClosedLoopAlone "Closed loop, actuator alone (thesis §4.2.2.1)"
  extends EHA.Systems.ClosedLoop(loadBench(J_load = 0));
end ClosedLoopAlone;
