# Monte Carlo of the closed-loop 20 mm step with the 0.32 kg.m2 inertia over the friction
# and leakage spread the thesis reports: what rise time and steady-state error to expect
# from a population of actuators, not from the one nominal model.
#
#   eha-cosim sweep scenarios/sweeps/step_inertia_mc.yaml                  # local, all CPUs
#   eha-cosim sweep scenarios/sweeps/step_inertia_mc.yaml --engine dask    # dask LocalCluster
#
# Scaling: raise sampling.runs (same seed: the first 40 runs stay the same and are not
# run again in the same --out), or switch to latin_hypercube for even coverage with fewer
# runs; on a cluster add --scheduler tcp://HOST:8786. See docs/sweeps.md.
name: step_inertia_mc
about: >-
  Closed-loop step with the inertia (thesis §4.2.2.2) over the measured breakaway
  friction spread (§4.1.1: 14.9 ± 4.8 N forward, 10.6 N reverse) and the internal
  leakage range of Table 7, with the friction_asymmetric, cylinder_leakage and
  pump_low_speed_leakage effects switched on.
scenario: ../step_inertia.yaml
parameters:
  # F_bk = 1 N turns the dimensionless friction_asymmetric_fwd/_rev factors (fractions of
  # F_bk) into the breakaway forces in newtons
  LoadBench.F_bk: 1 N
sampling: {method: monte_carlo, runs: 40, seed: 20240501}
axes:
  # forward breakaway: the thesis's measured mean and spread (§4.1.1), truncated at 0
  LoadBench.friction_asymmetric_fwd: {distribution: normal, mean: 14.9, std: 4.8, min: 0}
  # reverse breakaway: mean 10.6 N (§4.1.1); the thesis gives no spread: chosen the same
  # relative spread as forward (4.8/14.9 = 32 % -> 3.4 N)
  LoadBench.friction_asymmetric_rev: {distribution: normal, mean: 10.6, std: 3.4, min: 0}
  # cross-piston leakage K_ilc (lumped into K_ilp by the thesis, §3.3.2): the range of the
  # internal leakage coefficients of Table 7, log-uniform
  Hydraulics.cylinder_leakage_K: {distribution: loguniform, low: 1.4e-13 m3/(s.Pa), high: 2.6e-12 m3/(s.Pa)}
  # extra pump leakage at low speed and high pressure (chapter 5): 0 up to the largest
  # Table 7 coefficient
  Hydraulics.pump_low_speed_leakage_K: {distribution: uniform, low: 0 m3/(s.Pa), high: 2.6e-12 m3/(s.Pa)}
metrics:
  - {name: rise_time_5_95, metric: rise_time, signal: x, band: 5-95 %}
  - {name: steady_state_error, metric: steady_state_error, signal: x}
  - {name: overshoot, metric: overshoot, signal: x}
  - {name: settling_time_1pct, metric: settling_time, signal: x, band: 1 %}
  - {name: peak_speed, metric: peak_speed, signal: LoadBench.v}
  # with limits, a metric is also a pass/fail column: Table 3's requirements
  - {name: rise_time_req, metric: rise_time, signal: x, max: 120 ms}
  - {name: steady_state_error_req, metric: steady_state_error, signal: x, max: 0.2 mm}
scenario_checks: false
