within EHA;
package Effects "Catalogue of optional physics (docs/design.md ids), hosted in the components, OFF and exactly nominal by default"
  // Every effect is a set of parameters named <id>_<what> (plus, where the effect adds
  // states or delays, a structural switch `parameter Boolean use_<id> = false`) in the
  // component that hosts it.  At the default values the equations are exactly the
  // nominal thesis model (a factor 1, an added term times 0, or the switch off), so
  // one FMU can be fitted by changing parameters.  An augmented model is written as
  //   model X extends EHA.Systems.ClosedLoopInertia(hydraulics(entrained_air_fraction = 0.002)); end X;
  //
  // id                      host        parameters                                    physics
  // friction_asymmetric     LoadBench   friction_asymmetric_fwd (1), _rev (1),        F_b = F_bk (rev + (fwd - rev)(1 + tanh(v/v_s))/2)
  //                                     _coulomb (1), _v_stribeck (0.01 m/s)         F_fric = K_vp v + F_b (c + (1 - c) exp(-(v/v_st)^2)) tanh(v/v_s)
  //                                                                                   (thesis: 14.9 N forward, 10.6 N reverse, Coulomb drop after breakaway)
  // entrained_air           Hydraulics  entrained_air_fraction (0), _p_ref (1 atm),   1/beta_eff = 1/beta + eps (p_ref/p_abs)^(1/kappa)/(kappa p_abs), per chamber
  //                                     _kappa (1.4), _p_min (guard)
  // pump_low_speed_leakage  Hydraulics  pump_low_speed_leakage_K (0), _w (250 rpm),   K_ilp += K exp(-|w|/w_c) |dp|/p_c   (wider dead band when holding a load)
  //                                     _p (115 bar)
  // drive_delay             Servomotor  use_drive_delay (false), drive_delay_tau      w_cmd delayed by tau before the drive's own 4 ms + 2 ms delays
  //                                     (1 ms)                                        (the nominal tau_mech, tau_el are ordinary parameters and can be fitted too)
  // structural_compliance   LoadBench   use_structural_compliance (false),            piston M_piston and load M_load coupled by k, d; LVDT reads
  //                                     structural_compliance_k (1e7 N/m), _d         x + lvdt (x_l - x); needs M_load > 0 (J_load or M_lever)
  //                                     (2e3 N.s/m), _lvdt (1)
  // torque_limit            Servomotor  torque_limit_fraction (1)                     current limit I_max*fraction (motor torque saturation below nominal)
  // accumulator_dynamics    Hydraulics  use_accumulator_dynamics (false),             Eq. 3.8: p_acc + p_atm = (p_acc0 + p_atm)(V_g0/V_g)^k,
  //                                     accumulator_dynamics_V_g0 (0.22 l), _kappa (1) dV_g/dt = -(case drain - check-valve flows)
  // cylinder_leakage        Hydraulics  cylinder_leakage_K (0)                        Q_ilc = K_ilc (p_a - p_b), Eq. 3.5/3.6
  //
  // AllOnStepTest switches every effect on at a plausible magnitude: a check that
  // every effect branch compiles, is balanced and simulates.
  annotation(Documentation(info = "See docs/modelica.md, section 'Effect catalogue'."));
end Effects;
