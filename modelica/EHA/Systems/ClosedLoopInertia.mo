within EHA.Systems;
model ClosedLoopInertia "Closed loop with the 0.32 kg.m2 inertia on the lever (thesis §4.2.2.2)"
  extends EHA.Systems.ClosedLoop(loadBench(J_load = 0.32));
end ClosedLoopInertia;
