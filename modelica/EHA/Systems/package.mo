within EHA;
package Systems "Whole-system models: the same component models connected by equations (monolithic references)"
  // Connections (docs/design.md):
  //   controller.u_cmd -> servomotor.u_cmd     servomotor.w -> hydraulics.w
  //   hydraulics.T_pump -> servomotor.T_load   hydraulics.F_hyd -> loadBench.F_hyd
  //   loadBench.x, v -> hydraulics.x, v        loadBench.x_lvdt -> controller.x_meas
  // Variants are written as modifiers of the component instances, e.g.
  //   extends ClosedLoop(loadBench(J_load = 0.32));
  // so that every component parameter keeps its own name in the system
  // (loadBench.J_load, controller.Kp, hydraulics.V_dead, ...) and can be set directly.
  // The *Test models are closed (no inputs) for an independent compiler/simulator.
end Systems;
