within;
package EHA "Pump-controlled electro-hydrostatic actuator (EHA) of the thesis 'Design of hydraulic valveless control actuation system'"
  // Component models (each one becomes an FMU; interface names and SI units are
  // fixed by docs/design.md):
  //   Controller  - discrete proportional position loop, 1 kHz
  //   Servomotor  - servo drive (speed PI, current PI, delays) + BLDC motor, Eq. 3.13-3.15
  //   Hydraulics  - gear pump, cylinder chambers, inner circuit, relief valves, Eq. 3.3-3.12, 3.16
  //   LoadBench   - piston, friction, end stops, lever + inertia, external load, LVDT, Eq. 3.7
  // Effects   - catalogue of the optional physics (hosted in the components, off by default)
  // Systems   - whole-system models built from the same components (monolithic references)
  // Utilities - portable table look-up functions
  //
  // Conventions: SI units; pressures are GAUGE pressures (what the thesis's sensors
  // read); x > 0 extends chamber A; w > 0 pumps oil from chamber B into chamber A.
  // Language subset: see docs/modelica.md (no MSL, no algorithm sections in models,
  // no when-clauses except the single sampled clock of the Controller, ...).
  annotation(Documentation(info = "See docs/modelica.md"));
end EHA;
