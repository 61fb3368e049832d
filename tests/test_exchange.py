"""Exchange with other tool chains (docs/exchange.md): libcosim, fmpy, pythonfmu, CasADi, SSP,
container FMU. Short runs (0.15-0.2 s of the 0.5 s scenarios) keep this file near 20 s."""

from __future__ import annotations

import dataclasses
import zipfile
from pathlib import Path

import numpy as np
import pytest

from eha_cosim.errors import InputError

ROOT = Path(__file__).resolve().parent.parent
STEP_INERTIA = ROOT / "scenarios" / "step_inertia.yaml"
T_SHORT = 0.2
REC = ["LoadBench.x", "LoadBench.v", "Servomotor.w", "Hydraulics.p_a", "Controller.u_cmd"]


def _rel(a, b, name):
    """max |a - b| over the range of a (a relative error of the signal's swing)."""
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.ptp(a), 1e-300))


@pytest.fixture(scope="module")
def scenario(fmu_dir):
    """step_inertia at the 0.1 ms base step these exchange tests compare at (the scenario's
    own master block is tuned for speed, docs/coupling.md)."""
    from eha_cosim.scenario import MasterSettings, load_scenario

    sc = load_scenario(STEP_INERTIA)
    return dataclasses.replace(
        sc, master=MasterSettings(step=1e-4, step_multiples={"Controller": 10})
    )


#: the master block the exchange tests run step_inertia's YAML with
MASTER_01MS = "master: {algorithm: gauss-seidel, step: 0.1 ms, step_multiples: {Controller: 10}}"


def _at_01ms(text: str) -> str:
    import re

    return re.sub(r"^master: .*$", MASTER_01MS, text, count=1, flags=re.M)


def _short(sc, t=T_SHORT):
    return dataclasses.replace(sc, stop_time=t)


def _jacobi_master(sc, record=REC, t=T_SHORT, fmu_overrides=None, step=1e-4):
    """Our master, Jacobi, every FMU at the base step (what libcosim / the container do)."""
    from eha_cosim.master import CoSimulation, Jacobi
    from eha_cosim.runner import build_system

    return CoSimulation(
        build_system(sc, fmu_overrides=fmu_overrides),
        Jacobi(),
        step=step,
        stop_time=t,
        parameters=sc.parameters,
        inputs=dict(sc.inputs),
        record=record,
    ).run()


# ---------------------------------------------------------------------------------------
# 1. our FMUs in other importers


#: the Servomotor's transport delays moved off the 0.1 ms grid (see below)
OFF_GRID = {
    "Servomotor.tau_mech": 0.00405,
    "Servomotor.tau_el": 0.00205,
    "Servomotor.drive_delay_tau": 0.00105,
}


def test_libcosim_jacobi_matches_master(scenario):
    """libcosim's fixed-step algorithm on our component FMUs and our connection graph =
    our Jacobi at the same step. The communication points differ (libcosim's are integer
    ns / 1e9, ours t0 + n*h, an ulp apart at 621 of 2000 points), and the FMUs' results
    must not depend on that ulp, also where a transport delay of the Servomotor (1, 2,
    4 ms) makes a jump arrive exactly on a communication point (tests/test_build.py::
    test_result_independent_of_last_ulp_of_communication_times): measured agreement
    3e-14 of each swing over the whole run, for nominal and off-grid delays; 1e-12
    leaves a margin of 30 for round-off in the adaptive solvers."""
    from eha_cosim.exchange.libcosim import run_libcosim
    from eha_cosim.runner import build_system

    for extra, early_tol, tol in ((OFF_GRID, 1e-12, 1e-12), ({}, 1e-12, 1e-12)):
        sc = dataclasses.replace(scenario, parameters={**scenario.parameters, **extra})
        ours = _jacobi_master(sc)
        lc = run_libcosim(
            build_system(sc),
            step=1e-4,
            stop_time=T_SHORT,
            parameters=sc.parameters,
            inputs=dict(sc.inputs),
            record=REC,
        )
        assert ours.ok
        assert np.allclose(lc.time, ours.time[1:], rtol=0, atol=1e-12)
        early = lc.time < 0.1
        for k in REC:
            a, b = ours.data[k][1:], lc.data[k]
            assert np.array_equal(a[lc.time < 0.05], b[lc.time < 0.05]), k  # before the step
            if early_tol is not None:
                assert _rel(a[early], b[early], k) < early_tol, k  # round-off only
            assert _rel(a, b, k) < tol, k  # whole run


def test_fmpy_simulate_fmu_monolithic_equals_runner(scenario):
    from eha_cosim.exchange.fmpy_sim import simulate_scenario_fmpy
    from eha_cosim.runner import run_scenario

    sc = _short(scenario)
    f = simulate_scenario_fmpy(sc)
    r = run_scenario(sc, monolithic=True, write_files=False)
    assert r.complete and np.array_equal(f.time, r.result.time)
    outputs = [k for k in f.data if k not in sc.inputs and k in r.result.signals]
    assert {"LoadBench.x", "LoadBench.v", "Controller.u_cmd"} <= set(outputs)
    for k in outputs:
        assert np.array_equal(f.data[k], r.result.signals[k]), k  # bit for bit


# ---------------------------------------------------------------------------------------
# 2. others' FMUs in our master

PY_CONTROLLER = '''
from xml.etree.ElementTree import SubElement
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class UReal(Real):
    """pythonfmu 0.7 writes no units: add them to <Real>."""
    def __init__(self, name, unit=None, **kw):
        super().__init__(name, **kw)
        self._unit = unit

    def to_xml(self):
        e = super().to_xml()
        if self._unit:
            e.find("Real").set("unit", self._unit)
        return e


class PyController(Fmi2Slave):
    """EHA.Controller re-written in Python: w_ref = sat(Kp (x_ref - x_meas)) sampled every Ts at
    the start of doStep, u_cmd = u_max w_ref / w_max held (no direct feedthrough)."""
    description = "pythonfmu re-implementation of EHA.Controller"

    def __init__(self, **kw):
        super().__init__(**kw)
        self.Kp, self.w_max, self.u_max, self.Ts = 45000.0, 314.1592653589793, 10.0, 1e-3
        self.x_ref = self.x_meas = self.u_cmd = 0.0
        self._w, self._k, self._t = 0.0, 0, 0.0
        P, F = Fmi2Causality.parameter, Fmi2Variability.fixed
        for n, u in (("Kp", "rad/(s.m)"), ("w_max", "rad/s"), ("u_max", "V"), ("Ts", "s")):
            self.register_variable(UReal(n, unit=u, causality=P, variability=F))
        for n in OUT_AND_IN:
            self.register_variable(UReal(n[0], unit=n[2], causality=getattr(Fmi2Causality, n[1])))

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        for u in root.iter("Unknown"):
            u.set("dependencies", "")
        units = SubElement(root, "UnitDefinitions")
        root.remove(units)
        root.insert(1, units)
        for n in ("m", "V", "s", "rad/s", "rad/(s.m)", "mm"):
            SubElement(units, "Unit", name=n)
        return root

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t = start_time or 0.0

    def _sample_due(self, t):
        while self._k * self.Ts <= t + 1e-9 * self.Ts:
            self._w = min(max(self.Kp * (self.x_ref - self.x_meas), -self.w_max), self.w_max)
            self._k += 1
        self.u_cmd = self.u_max * self._w / self.w_max

    def exit_initialization_mode(self):
        import math
        self._k = max(0, math.ceil(self._t / self.Ts - 1e-9))
        self._sample_due(self._t)

    def do_step(self, t, h):
        self._sample_due(t)
        return True
'''

GOOD_IO = [("x_ref", "input", "m"), ("x_meas", "input", "m"), ("u_cmd", "output", "V")]
# wrong on purpose: output named 'u' (u_cmd missing), x_meas a parameter, x_ref in mm
BAD_IO = [("x_ref", "input", "mm"), ("x_meas", "parameter", "m"), ("u", "output", "V")]


def _build_py_controller(tmp_path, io, name="PyController"):
    from pythonfmu.builder import FmuBuilder

    src = PY_CONTROLLER.replace("OUT_AND_IN", repr(io)).replace("PyController", name)
    if any(r == "parameter" for _, r, _ in io):
        src = src.replace(
            "causality=getattr(Fmi2Causality, n[1]))",
            "causality=getattr(Fmi2Causality, n[1]), "
            "**({'variability': Fmi2Variability.fixed} if n[1] == 'parameter' else {}))",
        )
    d = tmp_path / name
    d.mkdir()
    script = d / f"{name}.py"
    script.write_text(src)
    return FmuBuilder.build_FMU(script, dest=tmp_path)


@pytest.fixture(scope="module")
def py_controller(tmp_path_factory, fmu_dir):
    return _build_py_controller(tmp_path_factory.mktemp("pyfmu"), GOOD_IO)


def _scenario_with(tmp_path, fmus: dict, stop="0.15 s") -> Path:
    text = _at_01ms(STEP_INERTIA.read_text())
    lines = "\n".join(f"  {k}: {v}" for k, v in fmus.items())
    text = text.replace("system: closed_loop\n", f"system: closed_loop\nfmus:\n{lines}\n", 1)
    text = text.replace("stop_time: 0.5 s", f"stop_time: {stop}")
    p = tmp_path / "scenario.yaml"
    p.write_text(text)
    return p


def test_pythonfmu_controller_replaces_ours_in_a_scenario(tmp_path, py_controller, scenario):
    """The scenario's fmus: mapping swaps in the pythonfmu FMU: no code changes; same result."""
    from eha_cosim.exchange import check_interface
    from eha_cosim.runner import build_system, run_scenario

    path = _scenario_with(tmp_path, {"Controller": py_controller})
    theirs = run_scenario(path, write_files=False)
    ours = run_scenario(_short(scenario, 0.15), write_files=False)
    assert theirs.complete and theirs.summary["settings"]["fmus"]["Controller"] == str(
        py_controller
    )
    assert check_interface(build_system(theirs.scenario)) == []
    for k in ("LoadBench.x", "Servomotor.w", "Controller.u_cmd"):
        assert _rel(ours.result.signals[k], theirs.result.signals[k], k) < 1e-9, k
    # and through run_scenario(fmu_overrides=...)
    again = run_scenario(
        _short(scenario, 0.15), write_files=False, fmu_overrides={"Controller": py_controller}
    )
    assert np.array_equal(again.result.signals["LoadBench.x"], theirs.result.signals["LoadBench.x"])


def test_wrong_interface_is_named(tmp_path, scenario, fmu_dir):
    from eha_cosim.eha import closed_loop
    from eha_cosim.exchange import InterfaceError, check_interface, require_interface

    bad = _build_py_controller(tmp_path, BAD_IO, name="BadController")
    # the runner (the master's validation) stops at the first problem, at the scenario's line
    with pytest.raises(InputError) as e:
        from eha_cosim.runner import run_scenario

        run_scenario(_scenario_with(tmp_path, {"Controller": bad}), write_files=False)
    assert "has no output 'u_cmd'" in str(e.value) and "scenario.yaml:" in str(e.value)
    # the exchange check names every problem
    sysd = closed_loop(fmu_dir)
    sysd.fmus["Controller"] = Path(bad)
    problems = check_interface(sysd, "Controller", inputs=["Controller.x_ref"])
    kinds = {(p.variable, p.kind) for p in problems}
    assert kinds == {("u_cmd", "missing"), ("x_meas", "causality"), ("x_ref", "unit")}, problems
    msg = "; ".join(map(str, problems))
    assert "has causality 'parameter': expected an input" in msg and "'mm': expected 'm'" in msg
    with pytest.raises(InterfaceError) as e:
        require_interface(sysd, "Controller", inputs=["Controller.x_ref"])
    assert "3 interface problem(s)" in str(e.value)


def _casadi_controller():
    ca = pytest.importorskip("casadi")
    dae = ca.DaeBuilder("ControllerCT")
    x_ref, x_meas = dae.add_u("x_ref"), dae.add_u("x_meas")
    kp, w_max, u_max, tau = (dae.add_p(n) for n in ("Kp", "w_max", "u_max", "tau"))
    u = dae.add_x("u")
    w = ca.fmin(ca.fmax(kp * (x_ref - x_meas), -w_max), w_max)
    dae.set_ode("u", (u_max * w / w_max - u) / tau)
    dae.add_y("u_cmd", u)
    for n, un in (
        ("x_ref", "m"),
        ("x_meas", "m"),
        ("Kp", "rad/(s.m)"),
        ("w_max", "rad/s"),
        ("u_max", "V"),
        ("tau", "s"),
        ("u", "V"),
        ("u_cmd", "V"),
    ):
        dae.set_unit(n, un)
    for n, v in (("Kp", 45000.0), ("w_max", 314.1592653589793), ("u_max", 10.0), ("tau", 2e-4)):
        dae.set_start(n, v)
    return dae


def test_casadi_me_fmu_through_cvode_wrapper(tmp_path, scenario):
    """CasADi DaeBuilder.export_fmu (FMI 3.0 ME) -> compiled -> CS wrapper (fmpy CVode) ->
    replaces the Controller (a continuous controller with a 0.2 ms lag) in the scenario."""
    import fmpy

    from eha_cosim.exchange.me import casadi_fmu, wrap_model_exchange
    from eha_cosim.runner import run_scenario

    me = casadi_fmu(_casadi_controller(), tmp_path / "ControllerCT_ME.fmu")
    md = fmpy.read_model_description(str(me))
    assert md.fmiVersion == "3.0" and md.modelExchange is not None and md.coSimulation is None
    # open loop: a 1 mm error -> u_cmd = 1.4324 V (1 - exp(-t/tau)), exact at 1e-6
    cs = wrap_model_exchange(me, tmp_path / "ControllerCT.fmu")
    sig = np.array(
        [(0.0, 1e-3, 0.0), (1.0, 1e-3, 0.0)],
        dtype=[("time", float), ("x_ref", float), ("x_meas", float)],
    )
    r = fmpy.simulate_fmu(str(cs), stop_time=1e-3, output_interval=1e-4, input=sig)
    exact = 10 * 45.0 / 314.1592653589793 * (1 - np.exp(-r["time"] / 2e-4))
    assert np.max(np.abs(r["u_cmd"] - exact)) < 1e-6
    # closed loop, in a scenario, no code changes
    out = run_scenario(
        _scenario_with(tmp_path, {"Controller": cs}, stop="0.15 s"), write_files=False
    )
    ref = run_scenario(_short(scenario, 0.15), write_files=False)
    assert out.complete
    x, x0 = out.result.signals["LoadBench.x"], ref.result.signals["LoadBench.x"]
    assert abs(x[-1] - x0[-1]) < 1e-4 and _rel(x0, x, "x") < 5e-3


def test_fmi3_cosimulation_fmu_in_master(tmp_path, scenario):
    """FMI 3.0 CS through fmpy's FMU3Slave: the container FMU exported as FMI 3.0 runs in our
    master and equals its FMI 2.0 twin."""
    from eha_cosim.exchange.container import container_system, export_container_fmu
    from eha_cosim.master import CoSimulation, Jacobi

    sc = _short(scenario, 0.05)
    res = {}
    for v in (2, 3):
        p = export_container_fmu(sc, tmp_path / f"C{v}.fmu", fmi_version=v)
        res[v] = CoSimulation(
            container_system(p),
            Jacobi(),
            step=1e-4,
            stop_time=0.05,
            inputs=dict(sc.inputs),
            record=["LoadBench.x", "Servomotor.w"],
        ).run()
    assert res[3].ok and res[3].stats.get("kernel") is False
    for k in ("LoadBench.x", "Servomotor.w"):
        assert np.array_equal(res[2].data[k], res[3].data[k])


# ---------------------------------------------------------------------------------------
# 3. SSP


def test_export_ssp_valid_and_reproduces(tmp_path, scenario):
    from eha_cosim.cli import main
    from eha_cosim.exchange.ssp import read_ssp, validate_ssp
    from eha_cosim.runner import run_scenario

    src = tmp_path / "short.yaml"
    src.write_text(STEP_INERTIA.read_text().replace("stop_time: 0.5 s", "stop_time: 0.15 s"))
    ssp = tmp_path / "out.ssp"
    assert main(["export-ssp", str(src), str(ssp)]) == 0
    assert validate_ssp(ssp) == []
    names = zipfile.ZipFile(ssp).namelist()
    assert {
        "SystemStructure.ssd",
        "resources/parameters.ssv",
        "resources/Controller.fmu",
        "resources/LoadBench.fmu",
    } <= set(names)
    ssd = zipfile.ZipFile(ssp).read("SystemStructure.ssd").decode()
    assert 'unit="rad/s"' in ssd and 'startElement="Hydraulics" startConnector="T_pump"' in ssd
    from fmpy.ssp.ssd import read_ssd  # a third-party reader (validates too)

    assert read_ssd(str(ssp)).system.name == "closed_loop"
    s = read_ssp(ssp)
    assert (
        s.parameters["LoadBench.J_load"] == 0.32
        and s.step == 5e-4
        and s.step_multiples == {"Controller": 2}
    )
    assert s.algorithm_options == {"order": 2}  # the coupling of issue 15 travels too
    s.cleanup()
    # eha-cosim run OUT.ssp == the scenario
    assert main(["run", str(ssp), "--out", str(tmp_path / "o"), "--no-plots", "-q"]) == 0
    from eha_cosim.results.csvio import read_csv

    got = read_csv(tmp_path / "o" / "result.csv")
    ref = run_scenario(src, write_files=False)
    np.testing.assert_allclose(got.time, ref.result.time, atol=1e-12)
    from eha_cosim.exchange.ssp import run_ssp

    out = run_ssp(ssp, write_files=False)
    for k, v in ref.result.signals.items():
        assert np.array_equal(out.result.signals[k], v), k
    assert [c["status"] for c in out.checks] == [c["status"] for c in ref.checks]


def test_ssp_edited_parameter_wins(tmp_path, scenario):
    """An SSV value changed by another tool is what runs (it overrides the scenario YAML)."""
    from eha_cosim.exchange.ssp import export_ssp, load_ssp_scenario

    ssp = export_ssp(_short(scenario, 0.05), tmp_path / "a.ssp")
    z = zipfile.ZipFile(ssp)
    items = {n: z.read(n) for n in z.namelist()}
    items["resources/parameters.ssv"] = items["resources/parameters.ssv"].replace(
        b'<ssv:Real value="45000.0" unit="rad/(s.m)"/>', b'<ssv:Real value="30" unit="rad/(s.mm)"/>'
    )
    with zipfile.ZipFile(ssp, "w") as z2:
        for n, d in items.items():
            z2.writestr(n, d)
    sc, s = load_ssp_scenario(ssp, tmp_path / "x")
    assert sc.parameters["Controller.Kp"] == pytest.approx(30000.0)


HAND_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<!-- written by hand in the style of OMSimulator's exported SSDs (not by eha-cosim) -->
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
    name="eha" version="1.0">
  <ssd:System name="root">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/bench.ssv"/>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="ctrl" type="application/x-fmu-sharedlibrary" source="resources/0001_ctrl.fmu">
        <ssd:Connectors>
          <ssd:Connector name="x_ref" kind="input"><ssc:Real unit="m"/></ssd:Connector>
          <ssd:Connector name="x_meas" kind="input"><ssc:Real unit="m"/></ssd:Connector>
          <ssd:Connector name="u_cmd" kind="output"><ssc:Real unit="V"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="parameters">
                <ssv:Parameters>
                  <ssv:Parameter name="x_ref"><ssv:Real value="10" unit="mm"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="motor" type="application/x-fmu-sharedlibrary" source="resources/0002_motor.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u_cmd" kind="input"><ssc:Real unit="V"/></ssd:Connector>
          <ssd:Connector name="T_load" kind="input"><ssc:Real unit="N.m"/></ssd:Connector>
          <ssd:Connector name="w" kind="output"><ssc:Real unit="rad/s"/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="hyd" type="application/x-fmu-sharedlibrary" source="resources/0003_hyd.fmu">
        <ssd:Connectors>
          <ssd:Connector name="w" kind="input"><ssc:Real unit="rad/s"/></ssd:Connector>
          <ssd:Connector name="x" kind="input"><ssc:Real unit="m"/></ssd:Connector>
          <ssd:Connector name="v" kind="input"><ssc:Real unit="m/s"/></ssd:Connector>
          <ssd:Connector name="F_hyd" kind="output"><ssc:Real unit="N"/></ssd:Connector>
          <ssd:Connector name="T_pump" kind="output"><ssc:Real unit="N.m"/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="bench" type="application/x-fmu-sharedlibrary" source="resources/0004_bench.fmu">
        <ssd:Connectors>
          <ssd:Connector name="F_hyd" kind="input"><ssc:Real unit="N"/></ssd:Connector>
          <ssd:Connector name="x" kind="output"><ssc:Real unit="m"/></ssd:Connector>
          <ssd:Connector name="v" kind="output"><ssc:Real unit="m/s"/></ssd:Connector>
          <ssd:Connector name="x_lvdt" kind="output"><ssc:Real unit="m"/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="ctrl" startConnector="u_cmd" endElement="motor" endConnector="u_cmd"/>
      <ssd:Connection startElement="motor" startConnector="w" endElement="hyd" endConnector="w"/>
      <ssd:Connection startElement="hyd" startConnector="T_pump" endElement="motor" endConnector="T_load"/>
      <ssd:Connection startElement="hyd" startConnector="F_hyd" endElement="bench" endConnector="F_hyd"/>
      <ssd:Connection startElement="bench" startConnector="x" endElement="hyd" endConnector="x"/>
      <ssd:Connection startElement="bench" startConnector="v" endElement="hyd" endConnector="v"/>
      <ssd:Connection startElement="bench" startConnector="x_lvdt" endElement="ctrl" endConnector="x_meas"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.1">
    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations>
          <oms:SimulationInformation>
            <oms:FixedStepMaster description="oms-ma" stepSize="1e-4" absoluteTolerance="1e-4" relativeTolerance="1e-4"/>
          </oms:SimulationInformation>
        </oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""

HAND_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="bench">
  <ssv:Parameters>
    <ssv:Parameter name="bench.J_load"><ssv:Real value="0.32" unit="kg.m2"/></ssv:Parameter>
    <ssv:Parameter name="bench.x_start"><ssv:Real value="-10" unit="mm"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""


def test_foreign_ssd_read_and_run(tmp_path, fmu_dir):
    """An SSD in OMSimulator's style (other component names, inline and file parameter
    bindings in other units, the step in OMSimulator's annotation) runs on the master and
    equals our own closed loop with the same settings."""
    from eha_cosim.eha import closed_loop
    from eha_cosim.exchange.ssp import read_ssp, run_ssp, validate_ssp
    from eha_cosim.master import CoSimulation, GaussSeidel

    res = tmp_path / "resources"
    res.mkdir()
    for i, (ours, theirs) in enumerate(
        (
            ("Controller", "ctrl"),
            ("Servomotor", "motor"),
            ("Hydraulics", "hyd"),
            ("LoadBench", "bench"),
        ),
        1,
    ):
        (res / f"000{i}_{theirs}.fmu").write_bytes((fmu_dir / f"{ours}.fmu").read_bytes())
    (res / "bench.ssv").write_text(HAND_SSV)
    ssd = tmp_path / "SystemStructure.ssd"
    ssd.write_text(HAND_SSD)
    assert validate_ssp(ssd) == [] and validate_ssp(res / "bench.ssv") == []
    s = read_ssp(ssd)
    assert s.step == 1e-4 and s.stop_time == 0.1 and len(s.connections) == 7
    assert s.parameters == pytest.approx(
        {"ctrl.x_ref": 0.01, "bench.J_load": 0.32, "bench.x_start": -0.01}
    )
    # zipped as an .ssp archive too
    arch = tmp_path / "hand.ssp"
    with zipfile.ZipFile(arch, "w") as z:
        z.write(ssd, "SystemStructure.ssd")
        for f in res.iterdir():
            z.write(f, f"resources/{f.name}")
    out = run_ssp(arch, write_files=False)
    assert out.complete
    ref = CoSimulation(
        closed_loop(fmu_dir),
        GaussSeidel(),
        step=1e-4,
        stop_time=0.1,
        parameters={"Controller.x_ref": 0.01, "LoadBench.J_load": 0.32, "LoadBench.x_start": -0.01},
        record=["LoadBench.x", "Servomotor.w"],
    ).run()
    assert np.array_equal(out.result.signals["bench.x"], ref.data["LoadBench.x"])
    assert np.array_equal(out.result.signals["motor.w"], ref.data["Servomotor.w"])


def test_foreign_ssd_unsupported_features_are_named(tmp_path, fmu_dir):
    from eha_cosim.exchange.ssp import read_ssp

    (tmp_path / "resources").mkdir()
    (tmp_path / "resources" / "0001_ctrl.fmu").write_bytes(
        (fmu_dir / "Controller.fmu").read_bytes()
    )
    nested = HAND_SSD.replace(
        '<ssd:Component name="motor"', '<ssd:System name="sub"/><ssd:Component name="motor"'
    )
    p = tmp_path / "n.ssd"
    p.write_text(nested)
    with pytest.raises(InputError, match="nested system 'sub' is not supported"):
        read_ssp(p)


# ---------------------------------------------------------------------------------------
# 4. container FMU


def test_container_fmu_in_fmpy_libcosim_and_master(tmp_path, scenario):
    """export-fmu -> one FMU; fmpy.simulate_fmu, libcosim and our master run it with the
    same numbers (bit for bit); against our master's Jacobi on the component FMUs it
    agrees as libcosim does (the container adds its fixed step to its time, ours is
    t0 + n*h: ulp-different communication points, see test_libcosim_jacobi_matches_master)."""
    from eha_cosim.cli import main
    from eha_cosim.exchange.container import container_system
    from eha_cosim.exchange.fmpy_sim import simulate_fmu_fmpy
    from eha_cosim.exchange.libcosim import run_libcosim
    from eha_cosim.master import CoSimulation, Jacobi

    rec = ["LoadBench.x", "Servomotor.w", "Hydraulics.p_a", "Controller.u_cmd"]
    src = tmp_path / "offgrid.yaml"
    extra = "".join(f"  {k}: {v}\n" for k, v in OFF_GRID.items())
    src.write_text(
        _at_01ms(STEP_INERTIA.read_text()).replace("parameters:\n", "parameters:\n" + extra, 1)
    )
    from eha_cosim.scenario import load_scenario

    sc = load_scenario(src)
    fmu = tmp_path / "StepInertia.fmu"
    assert main(["export-fmu", str(src), str(fmu)]) == 0
    a = simulate_fmu_fmpy(
        container_system(fmu), step=1e-4, stop_time=T_SHORT, inputs=dict(sc.inputs), record=rec
    )
    b = run_libcosim(
        container_system(fmu), step=1e-4, stop_time=T_SHORT, inputs=dict(sc.inputs), record=rec
    )
    c = CoSimulation(
        container_system(fmu),
        Jacobi(),
        step=1e-4,
        stop_time=T_SHORT,
        inputs=dict(sc.inputs),
        record=rec,
    ).run()
    m = _jacobi_master(sc, record=rec)
    early = m.time < 0.1
    for k in rec:
        assert np.array_equal(a.data[k], c.data[k]) and np.array_equal(b.data[k], c.data[k][1:]), k
        assert _rel(m.data[k][early], c.data[k][early], k) < 1e-12, k
        assert _rel(m.data[k], c.data[k], k) < 2e-3, k


#: a closed-loop scenario whose inputs are a table read from a CSV and a chirp
TABLE_CHIRP = """name: table_chirp
system: closed_loop
parameters: {LoadBench.J_load: 0.32 kg.m2, LoadBench.x_start: -10 mm}
inputs:
  Controller.x_ref: {signal: table, file: ref.csv, column: x_ref}
  LoadBench.T_ext: {signal: chirp, amplitude: 2 N.m, f0: 5 Hz, f1: 80 Hz, duration: 0.04 s,
                    start: 0.00505 s, method: logarithmic}
master: {algorithm: jacobi, step: 0.1 ms}
stop_time: 0.06 s
"""


def test_container_fmu_carries_the_scenario_inputs(tmp_path, fmu_dir):
    """fmpy.simulate_fmu on the exported FMU with no input and no settings reproduces the
    scenario: our master (Jacobi at the container's step) on the component FMUs, driven
    by the scenario's signals. The signals are bit-identical: the sources evaluate them on
    the master's grid t0 + k*h, so the load's step at 8.2 ms switches where the master's
    does although the container's t + h is 0.008199999999999999 there. What remains is
    the step the components are given (the container's h, ours t_k+1 - t_k: an ulp
    apart), measured <= 1.4e-13 of the swing, asserted 1e-11. The table's CSV is deleted
    before the run: the FMU carries its points."""
    import fmpy

    from eha_cosim.cli import main
    from eha_cosim.scenario import load_scenario

    csv = "time[s],x_ref[mm]\n0,-10\n0.01,-10\n0.03,5\n0.045,-2\n"
    (tmp_path / "tc.yaml").write_text(TABLE_CHIRP)
    step = tmp_path / "step.yaml"
    step.write_text(
        _at_01ms(STEP_INERTIA.read_text())
        .replace("stop_time: 0.5 s", "stop_time: 0.08 s")
        .replace(
            "LoadBench.T_ext: 0 N.m",
            "LoadBench.T_ext: {signal: step, time: 0.0082 s, height: 5 N.m}",
        )
    )
    rec = ["LoadBench.x", "Hydraulics.p_a"]
    for yaml in (step, tmp_path / "tc.yaml"):
        (tmp_path / "ref.csv").write_text(csv)
        sc = load_scenario(yaml)
        fmu = tmp_path / f"{yaml.stem}.fmu"
        assert main(["export-fmu", str(yaml), str(fmu)]) == 0
        (tmp_path / "ref.csv").unlink()
        # the container's step: the scenario's 0.1 ms, or less where export-fmu's check
        # rejected it (the step scenario: 0.05 ms)
        h = float(fmpy.read_model_description(str(fmu)).defaultExperiment.stepSize)
        m = _jacobi_master(sc, record=rec, t=sc.stop_time, step=h)
        assert m.ok
        # no settings (the FMU's DefaultExperiment; fmpy thins its output to at most
        # about a thousand points, a multiple of the step), and a 1 ms communication step
        # (many fixed steps of the container per call)
        for got in (
            fmpy.simulate_fmu(str(fmu), output=rec),
            fmpy.simulate_fmu(str(fmu), output=rec, output_interval=1e-3),
        ):
            every = round((got["time"][1] - got["time"][0]) / h)
            assert np.allclose(got["time"], m.time[::every], rtol=0, atol=1e-12)
            for k in rec:
                assert _rel(m.data[k][::every], got[k], k) < 1e-11, (yaml.stem, every, k)
        # the inputs matter: held at their start values the piston would not move
        assert np.ptp(got["LoadBench.x"]) > 2e-3


@pytest.mark.parametrize("version", [2, 3])
def test_container_fmu_inputs_overridden(tmp_path, scenario, version):
    """use_external_inputs = true: the inputs follow the values given to them, one fixed
    step later (they pass through the sources component like any connection of the
    Jacobi container); use_external.<input> = true: that input alone does, the others
    keep the scenario's signals; both false (default): values given are ignored."""
    import fmpy

    from eha_cosim.exchange.container import USE_EXTERNAL, USE_EXTERNAL_ONE, export_container_fmu
    from eha_cosim.master import CoSimulation, Jacobi
    from eha_cosim.runner import build_system

    h, stop = 1e-4, 0.05
    sc = _short(scenario, stop)
    fmu = export_container_fmu(sc, tmp_path / "C.fmu", fmi_version=version)
    grid = np.arange(round(stop / h) + 1) * h
    names = ("Controller.x_ref", "LoadBench.T_ext")
    given = np.zeros(grid.size, dtype=[("time", float)] + [(k, float) for k in names])
    given["time"] = grid
    given["Controller.x_ref"] = np.where(grid >= 0.01, 2e-3, -10e-3)
    given["LoadBench.T_ext"] = np.where(grid >= 0.02, 60.0, 0.0)  # [N.m]; scenario: 0

    def run(start_values):
        r = fmpy.simulate_fmu(
            str(fmu),
            stop_time=stop,
            output_interval=h,
            input=given,
            start_values=start_values,
            output=["LoadBench.x"],
        )
        return r["LoadBench.x"]

    def lagged(k):
        # the value given at t_(k-1) drives the step [t_k, t_k+1]; at t0 the one given there
        return lambda t: float(given[k][max(round(t / h) - 1, 0)])

    def master(overridden):
        inputs = {**sc.inputs, **{k: lagged(k) for k in overridden}}
        return CoSimulation(
            build_system(sc),
            Jacobi(),
            step=h,
            stop_time=stop,
            parameters=sc.parameters,
            inputs=inputs,
            record=["LoadBench.x"],
        ).run()

    internal = _jacobi_master(sc, record=["LoadBench.x"], t=stop)
    every = run({USE_EXTERNAL: True})
    x_ref_only = run({f"{USE_EXTERNAL_ONE}Controller.x_ref": True})
    ignored = run({USE_EXTERNAL: False})
    assert _rel(master(names).data["LoadBench.x"], every, "x") < 1e-11
    assert _rel(master(["Controller.x_ref"]).data["LoadBench.x"], x_ref_only, "x") < 1e-11
    assert _rel(internal.data["LoadBench.x"], ignored, "x") < 1e-11
    # they differ: the scenario's step comes at 50 ms, after the end of this run; the
    # given load torque pushes the piston where it is given
    assert np.max(np.abs(every - ignored)) > 1e-3
    assert np.max(np.abs(every - x_ref_only)) > 1e-4  # measured 4.5e-4 m


def test_container_fmu_step_chosen_by_its_check(tmp_path, fmu_dir):
    """export-fmu runs the container it writes in fmpy against the scenario's own run.
    open_loop_square_alone (its first 0.25 s) at its 0.1 ms: the container's Jacobi
    exchange goes unstable (p_a 12 800 % rms of its range, measured); the check halves the
    step until every shared output is within 5 % rms of its range (6.25 us: 3.7 %) and
    writes the container at that step. A given step that does not agree writes nothing;
    --no-verify writes it unchecked."""
    import fmpy

    from eha_cosim.exchange.container import (
        CONTAINER_TOLERANCE,
        container_errors,
        export_container,
    )
    from eha_cosim.runner import run_scenario
    from eha_cosim.scenario import load_scenario

    sc = dataclasses.replace(
        load_scenario(ROOT / "scenarios" / "open_loop_square_alone.yaml"), stop_time=0.25
    )
    assert sc.master.step == 1e-4
    done = export_container(sc, tmp_path / "OL.fmu")
    assert done.verified and done.path.exists()
    assert done.rejected[0][0] == 1e-4 and done.rejected[0][2] > 10  # > 1000 %: unstable
    assert all(err > CONTAINER_TOLERANCE for _, _, err in done.rejected)
    assert done.step < 1e-4 and done.worst[1] <= CONTAINER_TOLERANCE
    md = fmpy.read_model_description(str(done.path))
    assert float(md.defaultExperiment.stepSize) == done.step
    # read back: the written file, against a run of its own, gives the errors reported
    ref = run_scenario(sc, write_files=False, plots=False).result
    again = container_errors(done.path, ref)
    assert again.keys() == done.errors.keys()
    assert all(abs(again[k] - done.errors[k]) < 1e-12 for k in again)
    with pytest.raises(InputError, match=r"does not reproduce the scenario's run .*1e-05 s"):
        export_container(sc, tmp_path / "bad.fmu", step=1e-5)
    assert not (tmp_path / "bad.fmu").exists()
    unchecked = export_container(sc, tmp_path / "raw.fmu", verify=False)
    assert unchecked.step == 1e-4 and not unchecked.verified and unchecked.path.exists()


def test_container_fmu_unsupported_signal_is_named(tmp_path, scenario):
    from eha_cosim.exchange.container import export_container_fmu

    sc = _short(scenario, 0.01)
    sc = dataclasses.replace(sc, inputs={**sc.inputs, "LoadBench.T_ext": lambda t: 0.1 * t})
    with pytest.raises(
        InputError,
        match=r"input 'LoadBench.T_ext': a function .*supported "
        r"signals: constant, step, ramp, square, sine, chirp, table",
    ):
        export_container_fmu(sc, tmp_path / "C.fmu")
    assert not (tmp_path / "C.fmu").exists()


def test_sources_fmu_equals_the_signals(tmp_path):
    """The sources FMU alone under fmpy: every signal type, bit-identical to
    eha_cosim.scenario.signals on the grid (same formulas, operation for operation),
    and it passes fmpy's validation."""
    import fmpy
    from fmpy.validation import validate_fmu

    from eha_cosim.exchange.sources import SourceSpec, build_sources_fmu
    from eha_cosim.scenario import signals as S

    sigs = {
        "constant": S.Constant(3.5),
        "step": S.Step(0.02, 0.05, -0.01),
        "ramp": S.Ramp(height=1.0, start=0.01, duration=0.02),
        "ramp_slope": S.Ramp(slope=-2.0, start=0.01),
        "square": S.Square(1.0, 30.0, 0.1, 0.01, 0.3, 0.08),
        "sine": S.Sine(2.0, 17.0, 0.5, 0.003, 0.2, 0.09),
        "chirp": S.Chirp(1.0, 1.0, 50.0, 0.08, 0.01),
        "chirp_log": S.Chirp(1.0, 1.0, 50.0, 0.08, 0.01, method="logarithmic"),
        "table": S.Table([0.0, 0.013, 0.05, 0.07], [1.0, 2.0, -1.0, 3.0]),
        "table_1": S.Table([0.02], [4.0]),
    }
    fmu = build_sources_fmu(
        [SourceSpec(k, s, "m") for k, s in sigs.items()],
        tmp_path / "S.fmu",
        step=1e-4,
        stop_time=0.1,
    )
    assert validate_fmu(str(fmu)) == []
    # its sources/ compile warning-free, with -Wpedantic too (as the builder's wrapper)
    import subprocess

    from eha_cosim.fmubuild.fmu import CFLAGS, LDFLAGS, fmi_headers_dir

    zipfile.ZipFile(fmu).extractall(tmp_path / "x")
    src = tmp_path / "x" / "sources"
    gcc = subprocess.run(
        [
            "gcc",
            *CFLAGS,
            "-Wpedantic",
            *LDFLAGS,
            f"-I{fmi_headers_dir()}",
            f"-I{src}",
            str(src / "sources_fmu.c"),
            "-o",
            str(tmp_path / "s.so"),
            "-lm",
        ],
        capture_output=True,
        text=True,
    )
    assert gcc.returncode == 0 and gcc.stderr == "", gcc.stderr
    r = fmpy.simulate_fmu(str(fmu), stop_time=0.1, output_interval=1e-4)
    grid = np.arange(1001) * 1e-4
    assert np.array_equal(r["time"], grid)
    for k, s in sigs.items():
        assert np.array_equal(r[k], s(grid)), k


def test_cli_errors_are_one_line(tmp_path, capsys):
    from eha_cosim.cli import main

    assert main(["export-ssp", str(tmp_path / "nope.yaml"), str(tmp_path / "x.ssp")]) == 1
    assert "error:" in capsys.readouterr().err
    bad = tmp_path / "bad.ssp"
    bad.write_bytes(b"not a zip")
    assert main(["run", str(bad), "-q"]) == 1
