"""Tests of the generic FMI 2.0 CS wrapper and its Rosenbrock 2(3) solver
(eha_cosim/fmubuild/c), on fake models built directly with CasADi (tests/fake_fmu.py),
independent of the Modelica builder.

Main model: a stiff chamber (pressure state in Pa, nominal 1e7) driving a piston
(position nominal 1e-2 m, velocity), with a check-valve-like relief flow (ca.if_else),
a 1 kHz sampled controller (discrete variable using pre(z)) and a transport delay of the
position fed back into the flow.
"""

from __future__ import annotations

import ctypes
import math
import re
import threading
from pathlib import Path

import casadi as ca
import fmpy
import numpy as np
import pytest
from fake_fmu import FakeModel, bench_dostep, build_fmu, wrapper_warnings
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2LastSuccessfulTime,
)
from scipy.integrate import solve_ivp

H = 1e-3
N_STEPS = 50

# ----------------------------------------------------------------------------- models

P_NAMES = [
    "beta",
    "V",
    "A",
    "K_leak",
    "p_cv",
    "k_cv",
    "M",
    "k_s",
    "c",
    "Kp",
    "x_ref",
    "Kd",
    "tau",
    "p0",
    "t_nan",
]
P_START = [
    1.5e9,
    1e-5,
    1e-3,
    1e-12,
    1.02e7,
    1e-10,
    1.0,
    1e6,
    2e4,
    1e-3,
    0.01,
    2e-4,
    1.5e-3,
    1e7,
    1e9,
]


def chamber_model(name="Chamber", with_delay=True, with_disc=True) -> FakeModel:
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 3)
    u = ca.SX.sym("u", 1)
    p = ca.SX.sym("p", len(P_NAMES))
    P = {n: p[i] for i, n in enumerate(P_NAMES)}
    nz, nd = int(with_disc), int(with_delay)
    z = ca.SX.sym("z", nz)
    d = ca.SX.sym("d", nd)
    pc, xp, v = x[0], x[1], x[2]
    q_cv = ca.if_else(pc > P["p_cv"], P["k_cv"] * (pc - P["p_cv"]), 0)  # check valve
    q_in = u[0] + (z[0] if nz else 0) - (P["Kd"] * d[0] if nd else 0)
    # becomes NaN after t_nan (default never): solver failure test
    nanterm = ca.if_else(t > P["t_nan"], ca.sqrt(-1 - xp * xp), 0)
    dp = P["beta"] / P["V"] * (q_in - P["A"] * v - q_cv - P["K_leak"] * pc) + nanterm
    dv = (P["A"] * pc - P["k_s"] * xp - P["c"] * v) / P["M"]
    y = ca.vertcat(pc / 1e5, xp, q_cv, d[0] if nd else xp, z[0] if nz else 0)
    return FakeModel(
        name=name,
        t=t,
        x=x,
        u=u,
        p=p,
        z=z,
        d=d,
        xdot=ca.vertcat(dp, v, dv),
        y=y,
        e=ca.vertcat(xp) if nd else ca.SX(0, 1),
        zn=ca.vertcat(0.5 * z[0] + P["Kp"] * (P["x_ref"] - xp)) if nz else ca.SX(0, 1),
        x0=ca.vertcat(P["p0"], P["A"] * P["p0"] / P["k_s"], 0),
        z0=ca.SX.zeros(nz, 1),
        tau=ca.vertcat(P["tau"]) if nd else ca.SX(0, 1),
        clk=ca.vertcat(0.0, 1e-3),
        x_names=["p_c", "x_pos", "v_pos"],
        u_names=["Q_in"],
        p_names=P_NAMES,
        z_names=["Q_ctl"] if nz else [],
        y_names=["p_bar", "x_out", "Q_cv", "x_delayed", "Q_ctl_out"],
        p_start=P_START,
        u_start=[1e-5],
        x_nominal=[1e7, 1e-2, 1e-1],
    )


def controller_model() -> FakeModel:
    """NX == 0: sampled P controller (1 kHz) plus a delayed copy of the measurement."""
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 0)
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", 2)
    z = ca.SX.sym("z", 1)
    d = ca.SX.sym("d", 1)
    return FakeModel(
        name="Ctl",
        t=t,
        x=x,
        u=u,
        p=p,
        z=z,
        d=d,
        xdot=ca.SX(0, 1),
        y=ca.vertcat(z[0], d[0]),
        e=ca.vertcat(u[1]),
        zn=ca.vertcat(p[0] * (u[0] - u[1]) + 0.25 * z[0]),
        x0=ca.SX(0, 1),
        z0=ca.vertcat(0.0),
        tau=ca.vertcat(p[1]),
        clk=ca.vertcat(0.0, 1e-3),
        x_names=[],
        u_names=["x_ref", "x_meas"],
        p_names=["Kp", "tau"],
        z_names=["u_z"],
        y_names=["u_cmd", "x_meas_delayed"],
        p_start=[45000.0, 2.5e-3],
        u_start=[0.0, 0.0],
        x_nominal=[],
    )


def u_signal(k: int) -> float:
    """Piecewise constant input (held over each communication step)."""
    return 1.2e-5 + 1.5e-5 * math.sin(2 * math.pi * 40 * k * H)


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("cwrap")


@pytest.fixture(scope="module")
def chamber(build_dir):
    m = chamber_model()
    return m, build_fmu(m, build_dir)


@pytest.fixture(scope="module")
def chamber_unzipped(chamber, build_dir):
    m, fmu = chamber
    return m, fmpy.extract(str(fmu), str(build_dir / "chamber_unzipped"))


def make_slave(m, unzipdir, name="inst", start=None, callbacks=None, logging=False):
    md = fmpy.read_model_description(str(Path(unzipdir) / "modelDescription.xml"))
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=m.name, instanceName=name)
    s.instantiate(callbacks=callbacks, loggingOn=logging)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for k, v in (start or {}).items():
        s.setReal([m.vr[k]], [v])
    s.exitInitializationMode()
    return s


def capture_callbacks(messages: list):
    """fmi2CallbackFunctions whose logger appends (status, category, message). The wrapper
    passes the message as an escaped format string without arguments, so no native proxy
    (fmpy.logging.addLoggerProxy keeps one global logger) is needed."""

    def log(env, inst, status, category, message):
        messages.append((status, category.decode(), message.decode().replace("%%", "%")))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(log)
    libc = ctypes.CDLL(None)
    libc.calloc.restype = ctypes.c_void_p
    libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(lambda n, s: libc.calloc(n, s))
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(lambda p: libc.free(p))
    _KEEP.append((cb, log))  # the instance may outlive the test function's frame
    return cb


_KEEP: list = []


OUT = ["p_c", "x_pos", "v_pos", "p_bar", "x_out", "Q_cv", "x_delayed", "Q_ctl"]


def run(s, m, n, k0=0, t0=0.0, dt=H):
    """n communication steps starting at step k0; returns array [n, len(OUT)]."""
    vrs = [m.vr[v] for v in OUT]
    rows = []
    t = t0
    for k in range(k0, k0 + n):
        s.setReal([m.vr["Q_in"]], [u_signal(k)])
        s.doStep(t, dt)
        t = t0 + (k - k0 + 1) * dt
        rows.append(s.getReal(vrs))
    return np.array(rows)


# ----------------------------------------------------------------------------- reference


class ChamberNumpy:
    """The chamber model written again in numpy (independent of the CasADi expressions)."""

    def __init__(self, with_delay=True, with_disc=True, p=P_START):
        self.P = dict(zip(P_NAMES, p))
        self.nd, self.nz = int(with_delay), int(with_disc)

    def q_in(self, u, z, d):
        P = self.P
        return u + (z[0] if self.nz else 0.0) - (P["Kd"] * d[0] if self.nd else 0.0)

    def f(self, t, x, u, z, d):
        P = self.P
        pc, xp, v = x
        qcv = P["k_cv"] * (pc - P["p_cv"]) if pc > P["p_cv"] else 0.0
        dp = P["beta"] / P["V"] * (self.q_in(u, z, d) - P["A"] * v - qcv - P["K_leak"] * pc)
        return np.array([dp, v, (P["A"] * pc - P["k_s"] * xp - P["c"] * v) / P["M"]])

    def jac(self, t, x, u, z, d):
        P = self.P
        b = P["beta"] / P["V"]
        dq = P["k_cv"] if x[0] > P["p_cv"] else 0.0
        return np.array(
            [
                [-b * (dq + P["K_leak"]), 0.0, -b * P["A"]],
                [0.0, 0.0, 1.0],
                [P["A"] / P["M"], -P["k_s"] / P["M"], -P["c"] / P["M"]],
            ]
        )

    def x0(self):
        P = self.P
        return np.array([P["p0"], P["A"] * P["p0"] / P["k_s"], 0.0])

    def e(self, x):
        return np.array([x[1]])

    def disc(self, x, z):
        P = self.P
        return np.array([0.5 * z[0] + P["Kp"] * (P["x_ref"] - x[1])])

    def out(self, x, z, d):
        P = self.P
        qcv = P["k_cv"] * (x[0] - P["p_cv"]) if x[0] > P["p_cv"] else 0.0
        return [
            x[0],
            x[1],
            x[2],
            x[0] / 1e5,
            x[1],
            qcv,
            d[0] if self.nd else x[1],
            z[0] if self.nz else 0.0,
        ]


def reference(model: ChamberNumpy, n_steps: int, rtol=1e-10):
    """scipy Radau solution with the contract's semantics: inputs held per step, z updated
    at each sample instant (start of the step, after the input is set; t0 included),
    d(t) = e(x(t - tau)) from the dense solution (constant e(x0) before the start)."""
    tau = model.P["tau"]
    x = model.x0()
    z = np.zeros(model.nz)
    e0 = model.e(x)
    segs = []  # (ta, tb, dense solution)

    def d_at(t):
        if not model.nd:
            return np.zeros(0)
        s = t - tau
        if s <= 0.0:
            return e0
        for ta, tb, sol in reversed(segs):
            if ta <= s <= tb:
                return model.e(sol(s))
        raise AssertionError(s)

    scale = np.array([1e7, 1e-2, 1e-1])
    out = []
    for k in range(n_steps):
        ta, tb = k * H, (k + 1) * H
        u = u_signal(k)
        if model.nz:
            z = model.disc(x, z)  # sample instant t_k = k * 1 ms (d unused by disc)
        sol = solve_ivp(
            lambda t, xx: model.f(t, xx, u, z, d_at(t)),
            (ta, tb),
            x,
            method="Radau",
            rtol=rtol,
            atol=1e-10 * scale,
            jac=lambda t, xx: model.jac(t, xx, u, z, None),
            dense_output=True,
        )
        assert sol.success, sol.message
        x = sol.y[:, -1]
        segs.append((ta, tb, sol.sol))
        out.append(model.out(x, z, d_at(tb)))
    return np.array(out)


def rel_err(a, b):
    """max |a - b| / max |b| per column."""
    return np.max(np.abs(a - b), axis=0) / np.maximum(np.max(np.abs(b), axis=0), 1e-300)


# ----------------------------------------------------------------------------- tests


def test_wrapper_warning_free(chamber, build_dir):
    m, _ = chamber
    w = wrapper_warnings(build_dir / f"{m.name}_build" / "sources")
    assert w.strip() == "", w


def test_simulate_fmu_validates(chamber):
    m, fmu = chamber
    r = fmpy.simulate_fmu(str(fmu), stop_time=0.02, output_interval=1e-3, validate=True)
    assert len(r) == 21
    assert np.all(np.isfinite(r["p_bar"]))


def test_accuracy_vs_radau(chamber_unzipped):
    m, unz = chamber_unzipped
    s = make_slave(m, unz)
    got = run(s, m, N_STEPS)
    s.terminate()
    s.freeInstance()
    ref = reference(ChamberNumpy(), N_STEPS)
    err = rel_err(got, ref)
    print("relative errors:", dict(zip(OUT, err)))
    # the check valve must actually switch in this scenario
    assert ref[:, 5].max() > 0 and ref[:, 5].min() == 0
    assert np.all(err <= 1e-4), dict(zip(OUT, err))


def test_accuracy_no_delay_no_disc(build_dir):
    m = chamber_model("ChamberPlain", with_delay=False, with_disc=False)
    unz = fmpy.extract(str(build_fmu(m, build_dir)), str(build_dir / "plain"))
    s = make_slave(m, unz)
    vrs = [m.vr[v] for v in ("p_c", "x_pos", "v_pos")]
    got = []
    for k in range(40):
        s.setReal([m.vr["Q_in"]], [u_signal(k)])
        s.doStep(k * H, H)
        got.append(s.getReal(vrs))
    s.freeInstance()
    ref = reference(ChamberNumpy(with_delay=False, with_disc=False), 40)[:, :3]
    assert np.all(rel_err(np.array(got), ref) <= 1e-4)


def test_fmu_state_roundtrip_exact(chamber_unzipped):
    m, unz = chamber_unzipped
    s = make_slave(m, unz)
    run(s, m, 30)
    state = s.getFMUstate()
    a = run(s, m, 30, k0=30, t0=30 * H)
    s.setFMUstate(state)
    b = run(s, m, 30, k0=30, t0=30 * H)
    assert np.array_equal(a, b)
    # serialize, deserialize into a second, fresh instance
    blob = s.serializeFMUstate(state)
    s2 = make_slave(m, unz, name="other")
    run(s2, m, 3)  # move it somewhere else first
    st2 = s2.deSerializeFMUstate(blob)
    s2.setFMUstate(st2)
    c = run(s2, m, 30, k0=30, t0=30 * H)
    assert np.array_equal(a, c)
    assert s2.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(60 * H)
    # a corrupt blob is rejected, not crashed on
    with pytest.raises(FMICallException):
        s2.deSerializeFMUstate(blob[:-8])
    s.freeFMUstate(state)
    s2.freeFMUstate(st2)
    s.freeInstance()
    s2.freeInstance()


def test_two_instances_independent(chamber_unzipped):
    m, unz = chamber_unzipped
    solo = make_slave(m, unz, "solo")
    ref = run(solo, m, 40)
    solo.freeInstance()
    a = make_slave(m, unz, "a")
    b = make_slave(m, unz, "b", start={"p0": 8e6, "Kp": 3e-3, "solver.rtol": 1e-8})
    vrs = [m.vr[v] for v in OUT]
    ra = []
    for k in range(40):
        for s, u in ((a, u_signal(k)), (b, 0.5 * u_signal(k))):
            s.setReal([m.vr["Q_in"]], [u])
            s.doStep(k * H, H)
        ra.append(a.getReal(vrs))
        b.getReal(vrs)
    assert np.array_equal(np.array(ra), ref)
    assert b.getReal([m.vr["p_c"]])[0] != ra[-1][0]
    # parallel threads give the same results as sequential runs.  The instances are made
    # here, one after the other: fmpy's constructor changes the process's working
    # directory while it loads the library, so two made at once in threads can leave it
    # in the FMU's binaries folder (it did, on a CI run: every later test that resolves a
    # relative path failed)
    res = {}
    slaves = {f"t{i}": make_slave(m, unz, f"t{i}") for i in range(2)}

    def job(key):
        res[key] = run(slaves[key], m, 40)
        slaves[key].freeInstance()

    th = [threading.Thread(target=job, args=(key,)) for key in slaves]
    [t.start() for t in th]
    [t.join() for t in th]
    assert np.array_equal(res["t0"], ref) and np.array_equal(res["t1"], ref)
    a.freeInstance()
    b.freeInstance()


def test_nan_input_rejected(chamber_unzipped):
    m, unz = chamber_unzipped
    msgs = []
    cb = capture_callbacks(msgs)
    s = make_slave(m, unz, callbacks=cb)
    with pytest.raises(FMICallException) as ex:
        s.setReal([m.vr["Q_in"]], [float("nan")])
    assert ex.value.status == 3
    with pytest.raises(FMICallException):
        s.setReal([m.vr["Q_in"]], [float("inf")])
    assert any("Q_in" in msg and st == 3 and cat == "logStatusError" for st, cat, msg in msgs), msgs
    # the instance is still usable
    run(s, m, 2)
    # read-only, unknown vr, parameter after initialization
    with pytest.raises(FMICallException):
        s.setReal([m.vr["p_bar"]], [1.0])
    with pytest.raises(FMICallException):
        s.setReal([99999], [1.0])
    with pytest.raises(FMICallException):
        s.getReal([99999])
    assert any("99999" in msg for _, _, msg in msgs)
    with pytest.raises(FMICallException):
        s.setReal([m.vr["beta"]], [1e9])
    # zero-length calls of the other types are fine
    assert s.getInteger([]) == [] and s.getBoolean([]) == [] and s.getString([]) == []
    s.freeInstance()


def test_solver_failure_reported(chamber_unzipped):
    m, unz = chamber_unzipped
    msgs = []
    cb = capture_callbacks(msgs)
    s = make_slave(m, unz, callbacks=cb, start={"t_nan": 5.5e-3})
    with pytest.raises(FMICallException) as ex:
        run(s, m, 10)
    assert ex.value.status in (2, 3)
    txt = " ".join(msg for _, _, msg in msgs)
    assert "p_c" in txt and "NaN" in txt, txt
    t_fail = float(re.search(r"t = ([0-9.eE+-]+)", txt).group(1))
    assert t_fail == pytest.approx(5.5e-3, rel=1e-6)
    # a failed instance refuses to step on but can be reset
    with pytest.raises(FMICallException):
        s.doStep(t_fail, H)
    assert (
        "fmi2DoStep: not allowed in error mode (only in: step); a previous call failed"
        in msgs[-1][2]
    )
    s.reset()
    s.freeInstance()


def test_mode_table(chamber_unzipped):
    """The FMI state machine of the wrapper (the mode-mask table of c/fmi2_api.c): calls
    outside their modes are fmi2Error with one message naming the allowed modes."""
    m, unz = chamber_unzipped
    msgs = []
    md = fmpy.read_model_description(str(Path(unz) / "modelDescription.xml"))
    s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier=m.name, instanceName="modes")
    s.instantiate(callbacks=capture_callbacks(msgs))

    def refused(call, *args):
        with pytest.raises(FMICallException) as ex:
            call(*args)
        assert ex.value.status == 3
        return msgs[-1][2]

    assert (
        refused(s.doStep, 0.0, H) == "fmi2DoStep: not allowed in instantiated mode (only in: step)"
    )
    assert "(only in: initialization)" in refused(s.exitInitializationMode)
    assert "(only in: step, error)" in refused(s.terminate)
    assert s.getReal([m.vr["p_c"]]) == [1e7]  # start values before initialization
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    assert "in initialization mode (only in: instantiated)" in refused(
        s.setupExperiment, False, 0.0, 0.0
    )
    assert "(only in: instantiated)" in refused(s.enterInitializationMode)
    s.exitInitializationMode()
    s.setReal([m.vr["Q_in"]], [1e-5])
    s.doStep(0.0, H)
    # Model Exchange functions are refused in every mode
    enter_event_mode = s.dll.fmi2EnterEventMode
    enter_event_mode.argtypes, enter_event_mode.restype = [ctypes.c_void_p], ctypes.c_int
    assert enter_event_mode(s.component) == 3
    assert msgs[-1][2] == "fmi2EnterEventMode: Model Exchange is not supported by this FMU"
    s.terminate()
    assert "in terminated mode" in refused(s.doStep, H, H)
    assert "cannot be set after fmi2Terminate" in refused(s.setReal, [m.vr["Q_in"]], [0.0])
    s.getReal([m.vr["p_c"]])  # reading stays allowed
    s.reset()  # back to instantiated
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, H)
    s.terminate()
    s.freeInstance()


def test_time_mismatch_and_states(chamber_unzipped):
    m, unz = chamber_unzipped
    # states and discrete variables set in initialization mode override eha_init
    s = make_slave(m, unz, start={"p_c": 9e6, "Q_ctl": 1e-6})
    assert s.getReal([m.vr["p_c"], m.vr["Q_ctl"]]) == [
        9e6,
        pytest.approx(0.5e-6 + 1e-3 * (0.01 - 1e-2)),
    ]
    # libcosim-style communication points: tiny mismatches are fine
    s.setReal([m.vr["Q_in"]], [1e-5])
    s.doStep(0.0, 0.0010000000000000009)
    s.doStep(0.0010000000000000009, 0.001)
    s.doStep(0.002, 0.0005)  # variable step size
    with pytest.raises(FMICallException):
        s.doStep(0.01, 0.001)  # large mismatch
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    assert s.getReal([m.vr["p_c"]]) == [1e7]
    s.freeInstance()


def test_nx0_sampled_controller(build_dir):
    m = controller_model()
    unz = fmpy.extract(str(build_fmu(m, build_dir)), str(build_dir / "ctl"))
    s = make_slave(m, unz)
    xr, xm = m.vr["x_ref"], m.vr["x_meas"]
    meas = [0.001 * k * k for k in range(20)]
    z = 0.0
    for k in range(20):
        s.setReal([xr, xm], [0.01, meas[k]])
        if k == 0:
            pass
        s.doStep(k * H, H)
        # expected: z updated at the start of step k (k >= 1; the t0 update used the
        # start inputs 0, 0); output delay 2.5 ms of the held measurement
        z = 0.0 if k == 0 else 45000.0 * (0.01 - meas[k]) + 0.25 * z
        j = math.floor((k + 1) - 2.5)
        u_cmd, dl = s.getReal([m.vr["u_cmd"], m.vr["x_meas_delayed"]])
        assert u_cmd == pytest.approx(z, rel=1e-12, abs=1e-12)
        assert dl == (meas[j] if j >= 0 else 0.0), (k, dl)
    s.freeInstance()


def test_dostep_cost(chamber, build_dir):
    m, _ = chamber
    us = bench_dostep(build_dir / f"{m.name}_build", m, 2000, H, "Q_in", 1.2e-5, 1.5e-5, "p_bar")
    print(f"C-side set input + doStep + get output: {us:.2f} us per 1 ms step")
    assert us < 500


def lag_model() -> FakeModel:
    """x' = a (d - x), d = u(t - tau): a delayed input that jumps at every communication
    point, so the delayed value jumps inside the solver's steps (breakpoints)."""
    t, x, u = ca.SX.sym("t"), ca.SX.sym("x", 1), ca.SX.sym("u", 1)
    p, d = ca.SX.sym("p", 2), ca.SX.sym("d", 1)
    return FakeModel(
        name="Lag",
        t=t,
        x=x,
        u=u,
        p=p,
        z=ca.SX.sym("z", 0),
        d=d,
        xdot=p[0] * (d - x),
        y=ca.vertcat(x[0], d[0]),
        e=ca.vertcat(u[0]),
        zn=ca.SX(0, 1),
        x0=ca.vertcat(0.0),
        z0=ca.SX(0, 1),
        tau=ca.vertcat(p[1]),
        clk=ca.vertcat(0.0, 0.0),
        x_names=["x"],
        u_names=["u"],
        p_names=["a", "tau"],
        z_names=[],
        y_names=["y", "u_delayed"],
        p_start=[2000.0, 1.3e-3],
        u_start=[0.25],
        x_nominal=[1.0],
    )


def test_delayed_jumps_exact(build_dir):
    m = lag_model()
    unz = fmpy.extract(str(build_fmu(m, build_dir)), str(build_dir / "lag"))
    s = make_slave(m, unz)
    a, tau = m.p_start
    useq = [math.cos(0.7 * k) for k in range(40)]
    d_of = lambda t: m.u_start[0] if t - tau < 0 else useq[int(math.floor((t - tau) / H + 1e-9))]  # noqa: E731
    x = 0.0
    for k in range(40):
        s.setReal([m.vr["u"]], [useq[k]])
        s.doStep(k * H, H)
        # exact solution over [kH, (k+1)H]: d is constant between kH+tau-breakpoints
        ta, tb = k * H, (k + 1) * H
        tm = (k - 1) * H + tau  # the only breakpoint inside this step (tau in (H, 2H))
        for t0, t1 in ((ta, tm), (tm, tb)) if ta < tm < tb else ((ta, tb),):
            dv = d_of(0.5 * (t0 + t1))
            x = dv + (x - dv) * math.exp(-a * (t1 - t0))
        y, dl = s.getReal([m.vr["y"], m.vr["u_delayed"]])
        assert dl == d_of(tb)
        assert abs(y - x) <= 1e-4, (k, y, x)  # |x| ~ 1; measured ~2e-5 at rtol 1e-6
    s.freeInstance()
