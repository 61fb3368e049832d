within EHA;
model Servomotor "Speed-controlled servo drive + BLDC motor (Eq. 3.13-3.15): u_cmd -> speed PI -> current PI -> motor"
  // Structure (thesis §3.3.5, Fig. 32; delays §4.1.3):
  //   w_cmd   = u_cmd*w_max/u_max                      analog command, +-10 V = +-3000 rpm
  //   w_cmd_d = delay(w_cmd, tau_el + tau_mech)         electrical 2 ms + mechanical 4 ms
  //   i_ref   = clamp(PI_w(w_cmd_d - w), +-I_max)       speed loop
  //   V       = clamp(PI_i(i_ref - i) + k_emf K_w w, +-V_supply)  current loop, 56 V bus
  //   L di/dt = V - R i - K_w w                         Eq. 3.13
  //   T_m     = K_t i                                   Eq. 3.14
  //   J dw/dt = T_m - K_vm w - T_load                   Eq. 3.15 / 3.16 (T_load = pump torque)
  // Where the delays sit: the thesis measured them as pure lags of the responses to a
  // step of the drive's analog input (2 ms for a current step in torque mode, 6 ms =
  // 2 + 4 ms for a speed step) and its Simulink model adds them at the current and speed
  // outputs.  The one path the two measurements share is the analog input: in torque
  // mode it is the current reference, in speed mode the speed reference, and a digital
  // drive's current and speed loops run far faster than 2 ms.  Both delays therefore act
  // on the analog command, as one transport delay of tau_el + tau_mech: the measured lags
  // are reproduced and neither delay sits inside a loop or in a feedback measurement.
  // (A 2 ms delay inside the speed loop reads the same on the steps but not under load
  // at the current limit: docs/diagnose.md, "the independent rig's healthy mismatch".)
  // The drive gains are unknown (a black box estimated in the thesis from an unloaded
  // 3000 rpm step and a chirp, §4.1.3): the values below are identified on the thesis
  // figures (eha-cosim identify, docs/identification.md).  The current loop cancels the
  // winding pole (Ki_i/Kp_i = R/L) and feeds the back-EMF forward (k_emf, uncertain:
  // whether and how fully the drive compensates it is not known).
  // The PI integrators use back-calculation anti-windup on the clamped output
  // (k_aw = 0 gives a plain PI with clamped output).
  //
  // Effects hosted here (see EHA.Effects): drive_delay, torque_limit.
  parameter Real w_max(unit = "rad/s", min = 0) = 314.1592653589793 "speed at +-u_max: 3000 rpm (Table 6)"
    annotation(__EHA_uncertain(lower = 298, upper = 330, scale = "linear",
      reason = "analog speed scaling +-10 V = +-3000 rpm (§3.2): +-5 % tolerance of the drive's analog input and its set-up"));
  parameter Real u_max(unit = "V", min = 0) = 10 "analog command range +-10 V (§3.2)";
  parameter Real R(unit = "Ohm", min = 0) = 35e-3 "terminal resistance ph-ph (Table 5)";
  parameter Real L(unit = "H", min = 0) = 34.8e-6 "terminal inductance ph-ph (Table 5)";
  parameter Real K_t(unit = "N.m/A", min = 0) = 0.174 "torque constant (Table 5)";
  parameter Real K_w(unit = "V.s/rad", min = 0) = 0.14228451912415443 "speed constant 14.9e-3 V/rpm (Table 5) = 14.9e-3*60/(2 pi) V.s/rad";
  parameter Real J(unit = "kg.m2", min = 0) = 5.0e-4 "motor-pump inertia J_mp: chosen, rotor 4.2e-4 (Table 5) + ~0.8e-4 for pump gears and coupling (thesis: unknown, 'a little more')"
    annotation(__EHA_uncertain(lower = 4.3e-4, upper = 7e-4, scale = "linear",
      reason = "rotor 4.2e-4 kg.m2 (Table 5) plus pump gears and coupling, which the thesis gives only as 'a little more'"));
  parameter Real K_vm(unit = "N.m.s/rad", min = 0) = 1e-4 "motor + pump viscous friction: chosen (unknown in thesis; 0.03 N.m at 3000 rpm, consistent with the near-zero no-load current)"
    annotation(__EHA_uncertain(lower = 1e-5, upper = 3e-3, scale = "log",
      reason = "unknown in the thesis (Eq. 3.15): 0.003..0.9 N.m at 3000 rpm, bounded by the small no-load current"));
  parameter Real V_supply(unit = "V", min = 0) = 56 "DC bus, clamp of the current-loop output (Table 2, Table 5)";
  parameter Real I_max(unit = "A", min = 0) = 49.61 "identified (eha-cosim identify, docs/identification.md), was 70; drive current limit: chosen, between the drive's nominal 40 A (§3.5) and the motor's stall current 18 N.m / K_t = 103 A (Table 5)"
    annotation(__EHA_uncertain(lower = 40, upper = 110, scale = "linear",
      reason = "drive current limit, not given: the Bamobil-D3 drive is rated 40 A nominal (§3.5), its peak limit is not stated; the motor's stall current 18 N.m / K_t = 103 A (Table 5) bounds it above; a limit below the drive's rating is the effect torque_limit, not this spread"));
  parameter Real tau_mech(unit = "s", min = 0) = 4e-3 "mechanical delay, on the analog command (§4.1.3)"
    annotation(__EHA_uncertain(lower = 3e-3, upper = 5e-3, scale = "linear",
      reason = "mechanical delay 4 ms read as a pure lag off a measured speed step (§4.1.3), ~1 ms reading resolution; an extra delay beyond this spread is the effect drive_delay"));
  parameter Real tau_el(unit = "s", min = 0) = 2e-3 "electrical delay, on the analog command (§4.1.3)"
    annotation(__EHA_uncertain(lower = 1.5e-3, upper = 2.5e-3, scale = "linear",
      reason = "electrical delay 2 ms read as a pure lag off a measured current step (§4.1.3); an extra delay beyond this spread is the effect drive_delay"));
  parameter Real Kp_w(unit = "A.s/rad", min = 0) = 0.4537 "identified (eha-cosim identify, docs/identification.md), was 0.575; speed-loop proportional gain: chosen, J*200 rad/s/K_t (unknown in thesis, §4.1.3)"
    annotation(__EHA_uncertain(lower = 0.1, upper = 2.0, scale = "log",
      reason = "speed-loop P gain of a black-box drive (§4.1.3): J x (40..800 rad/s)/K_t, crossover well below the 2 ms delay limit"));
  parameter Real Ki_w(unit = "A/rad", min = 0) = 10.66 "identified (eha-cosim identify, docs/identification.md), was 11.5; speed-loop integral gain: chosen, Kp_w/Ti with Ti = 50 ms (unknown in thesis, §4.1.3; a slow integral reproduces the speed droop under load of §4.3)"
    annotation(__EHA_uncertain(lower = 1.0, upper = 100.0, scale = "log",
      reason = "speed-loop I gain of a black-box drive (§4.1.3): Ti = Kp_w/Ki_w between ~5 ms and ~1 s"));
  parameter Real k_aw_w(unit = "1/s", min = 0) = 165.3 "identified (eha-cosim identify, docs/identification.md), was 200; speed-loop anti-windup back-calculation gain: chosen, 10/Ti (0 = none)"
    annotation(__EHA_uncertain(lower = 10.0, upper = 2000.0, scale = "log",
      reason = "speed-loop anti-windup gain, unknown: 10..2000 1/s (how fast the integrator unwinds at the current limit)"));
  parameter Real Kp_i(unit = "V/A", min = 0) = 0.3133 "identified (eha-cosim identify, docs/identification.md), was 0.0696; current-loop proportional gain: chosen, L*2000 rad/s (unknown in thesis)"
    annotation(__EHA_uncertain(lower = 0.017, upper = 0.7, scale = "log",
      reason = "current-loop P gain of a black-box drive: L x (500..20000 rad/s), a current-loop bandwidth up to ~3 kHz"));
  parameter Real Ki_i(unit = "V/(A.s)", min = 0) = 315.1 "identified (eha-cosim identify, docs/identification.md), was 70; current-loop integral gain: chosen, R*2000 rad/s (cancels the L/R pole; unknown in thesis)"
    annotation(__EHA_uncertain(lower = 17.5, upper = 700, scale = "log",
      reason = "current-loop I gain of a black-box drive: R x (500..20000 rad/s), i.e. near pole-zero cancellation of L/R"));
  parameter Real k_emf(unit = "1", min = 0, max = 1) = 1 "back-EMF feed-forward of the current loop: chosen 1, full compensation (the usual servo-drive design; the thesis's drive is a black box, §4.1.3)"
    annotation(__EHA_uncertain(lower = 0, upper = 1, scale = "linear",
      reason = "whether the black-box drive feeds the back-EMF K_w w forward into its current loop is not known (§4.1.3): 0 none .. 1 full"));
  parameter Real k_aw_i(unit = "1/s", min = 0) = 1000 "current-loop anti-windup back-calculation gain: chosen, 1/Ti = R/L (0 = none)"
    annotation(__EHA_uncertain(lower = 100, upper = 10000, scale = "log",
      reason = "current-loop anti-windup gain, unknown: 100..10000 1/s"));
  parameter Real aw_clamp_w(unit = "1", min = 0, max = 1) = 0 "speed-loop anti-windup structure: 0 = back-calculation with k_aw_w (nominal, the structure the drive gains were identified with), 1 = clamping (conditional integration: the integrator stops while the current reference is limited and the error drives it further into the limit; docs/validation.md, 10 V open loop)";
  // --- effect drive_delay: an extra transport delay of the speed command ---
  parameter Boolean use_drive_delay = false "effect drive_delay: add a transport delay of the speed command (structural)" annotation(Evaluate = true);
  parameter Real drive_delay_tau(unit = "s", min = 0) = 1e-3 "effect drive_delay: extra command delay (chosen magnitude; only used if use_drive_delay)";
  // --- effect torque_limit: current (torque) saturation below I_max ---
  parameter Real torque_limit_fraction(unit = "1", min = 0, max = 1) = 1 "effect torque_limit: available fraction of I_max (1 = nominal)";

  input Real u_cmd(unit = "V") "speed command, +-10 V = +-3000 rpm";
  input Real T_load(unit = "N.m") "load torque on the shaft (pump torque, Eq. 3.16)";
  output Real w(unit = "rad/s", start = 0, fixed = true) "motor = pump speed";
  output Real i(unit = "A", start = 0, fixed = true) "motor current";
  output Real T_m(unit = "N.m") "motor torque";

  Real w_cmd(unit = "rad/s") "speed command";
  Real w_cmd_e(unit = "rad/s") "speed command after the optional extra delay (effect drive_delay)";
  Real w_cmd_d(unit = "rad/s") "speed command after the electrical and mechanical delays";
  Real e_w(unit = "rad/s") "speed error";
  Real i_int(unit = "A", start = 0, fixed = true) "speed-loop integrator";
  Real i_ref_u(unit = "A") "unclamped current reference";
  Real i_ref(unit = "A") "current reference, clamped to +-I_lim";
  Real I_lim(unit = "A") "current limit in use";
  Real e_i(unit = "A") "current error";
  Real V_int(unit = "V", start = 0, fixed = true) "current-loop integrator";
  Real V_u(unit = "V") "unclamped voltage command";
  Real V(unit = "V") "motor terminal voltage, clamped to +-V_supply";
equation
  w_cmd = u_cmd*w_max/u_max;
  if use_drive_delay then
    w_cmd_e = delay(w_cmd, drive_delay_tau);
  else
    w_cmd_e = w_cmd;
  end if;
  // both drive delays on the analog command (§4.1.3; see the structure above)
  w_cmd_d = delay(w_cmd_e, tau_el + tau_mech);
  // speed loop
  I_lim = I_max*torque_limit_fraction;
  e_w = w_cmd_d - w;
  i_ref_u = Kp_w*e_w + i_int;
  i_ref = min(max(i_ref_u, -I_lim), I_lim);
  // back-calculation tracks the integrator to (limit - P term): after a full reversal
  // the P term is ~4x the limit, so the integrator ends far on the other side and must
  // unwind with the integral time; clamping keeps it where it was
  der(i_int) = if aw_clamp_w > 0.5 then
      (if (i_ref_u > I_lim and e_w > 0) or (i_ref_u < -I_lim and e_w < 0) then 0 else Ki_w*e_w)
    else Ki_w*e_w + k_aw_w*(i_ref - i_ref_u);
  // current loop
  e_i = i_ref - i;
  V_u = Kp_i*e_i + V_int + k_emf*K_w*w;
  V = min(max(V_u, -V_supply), V_supply);
  der(V_int) = Ki_i*e_i + k_aw_i*(V - V_u);
  // motor, Eq. 3.13-3.15
  L*der(i) = V - R*i - K_w*w;
  T_m = K_t*i;
  J*der(w) = T_m - K_vm*w - T_load;
end Servomotor;
