"""Test helpers: build FMI 2.0 CS FMUs from small CasADi models with the generic C wrapper.

Independent of the project's Modelica builder: a model is given directly as CasADi SX
expressions following the contract of ``eha_cosim/build/c/eha_model.h``; this module
generates ``model_funcs.c/.h`` with ``casadi.CodeGenerator``, writes ``model_data.h`` and
``modelDescription.xml`` by hand, compiles ``fmi2_wrapper.c solver.c model_funcs.c`` with
gcc and zips everything into a ``.fmu``.

    m = FakeModel(name="Chamber", t=t, x=x, u=u, p=p, z=z, d=d, xdot=..., y=..., ...)
    fmu = build_fmu(m, tmp_path)          # -> Path to Chamber.fmu
    m.funcs()                             # the same functions, callable from Python

Value references are assigned in this order: parameters, solver settings, inputs,
states, derivatives, outputs, discrete variables (see ``FakeModel.vr``).
"""
from __future__ import annotations

import os
import subprocess
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import casadi as ca
import fmpy
import numpy as np

from eha_cosim.build.cdriver import c_cost, compile_driver, write_data

C_DIR = Path(__file__).resolve().parents[1] / "eha_cosim" / "build" / "c"
FMI_HEADERS = Path(os.path.dirname(fmpy.__file__)) / "c-code"
SOLVER_NAMES = ("solver.rtol", "solver.atol", "solver.h_max")

KIND_PARAM, KIND_INPUT, KIND_STATE, KIND_DERIV, KIND_OUTPUT, KIND_DISCRETE, KIND_SOLVER = range(7)


def _sx(n: int, name: str):
    return ca.SX.sym(name, n)


@dataclass
class FakeModel:
    """A model in the form of eha_model.h. Symbols t, x, u, p, z, d are SX column vectors;
    the expressions may use them as the contract allows (x0, z0: t, u, p; tau, clk: p)."""

    name: str
    t: ca.SX
    x: ca.SX
    u: ca.SX
    p: ca.SX
    z: ca.SX
    d: ca.SX
    xdot: ca.SX
    y: ca.SX
    e: ca.SX
    zn: ca.SX
    x0: ca.SX
    z0: ca.SX
    tau: ca.SX
    clk: ca.SX
    x_names: list[str]
    u_names: list[str]
    p_names: list[str]
    z_names: list[str]
    y_names: list[str]
    p_start: list[float]
    u_start: list[float]
    x_nominal: list[float]
    solver_start: tuple[float, float, float] = (1e-6, 1e-6, 1e-3)
    time_dependent: bool = True
    guid: str = field(default_factory=lambda: "{" + str(uuid.uuid4()) + "}")

    # ---- sizes and value references
    @property
    def sizes(self):
        return dict(nx=self.x.numel(), nu=self.u.numel(), np=self.p.numel(),
                    nz=self.z.numel(), nd=self.d.numel(), ny=self.y.numel())

    def variables(self):
        """[(name, kind, index)] in value-reference order (vr = position)."""
        v = [(n, KIND_PARAM, i) for i, n in enumerate(self.p_names)]
        v += [(n, KIND_SOLVER, i) for i, n in enumerate(SOLVER_NAMES)]
        v += [(n, KIND_INPUT, i) for i, n in enumerate(self.u_names)]
        v += [(n, KIND_STATE, i) for i, n in enumerate(self.x_names)]
        v += [(f"der({n})", KIND_DERIV, i) for i, n in enumerate(self.x_names)]
        v += [(n, KIND_OUTPUT, i) for i, n in enumerate(self.y_names)]
        v += [(n, KIND_DISCRETE, i) for i, n in enumerate(self.z_names)]
        return v

    @property
    def vr(self) -> dict[str, int]:
        return {n: i for i, (n, _, _) in enumerate(self.variables())}

    # ---- CasADi functions of the contract
    def funcs(self) -> dict[str, ca.Function]:
        a = [self.t, self.x, self.u, self.p, self.z, self.d]
        an = ["t", "x", "u", "p", "z", "d"]
        return {
            "eha_ode": ca.Function("eha_ode", a, [self.xdot], an, ["xdot"]),
            "eha_jac": ca.Function("eha_jac", a, [ca.densify(ca.jacobian(self.xdot, self.x))], an, ["J"]),
            "eha_out": ca.Function("eha_out", a, [self.y], an, ["y"]),
            "eha_dly": ca.Function("eha_dly", a, [self.e], an, ["e"]),
            "eha_disc": ca.Function("eha_disc", a, [self.zn], an, ["zn"]),
            "eha_init": ca.Function("eha_init", [self.t, self.u, self.p], [self.x0, self.z0],
                                    ["t", "u", "p"], ["x0", "z0"]),
            "eha_par": ca.Function("eha_par", [self.p], [self.tau, self.clk], ["p"], ["tau", "clk"]),
        }

    def start_values(self):
        f = self.funcs()
        x0, z0 = f["eha_init"](0.0, self.u_start, self.p_start)
        return [float(v) for v in ca.DM(x0).full().ravel()], [float(v) for v in ca.DM(z0).full().ravel()]


def _c_array(vals) -> str:
    vals = list(vals) or [0.0]
    return "{" + ", ".join(repr(float(v)) for v in vals) + "}"


def write_model_data(m: FakeModel, path: Path) -> None:
    s = m.sizes
    rows = ",\n".join(f"    {{{i}u, {k}, {j}, {_cstr(n)}}}" for i, (n, k, j) in enumerate(m.variables()))
    path.write_text(f"""/* model_data.h for {m.name} (written by tests/fake_fmu.py) */
#ifndef MODEL_DATA_H
#define MODEL_DATA_H
#include "eha_model.h"
#include "model_funcs.h"
#define EHA_MODEL_IDENTIFIER "{m.name}"
#define EHA_GUID "{m.guid}"
#define EHA_NX {s['nx']}
#define EHA_NU {s['nu']}
#define EHA_NP {s['np']}
#define EHA_NZ {s['nz']}
#define EHA_ND {s['nd']}
#define EHA_NY {s['ny']}
#define EHA_NVARS {len(m.variables())}
#define EHA_ODE_TIME_DEPENDENT {1 if m.time_dependent else 0}
static const double eha_p_start[EHA_NP > 0 ? EHA_NP : 1] = {_c_array(m.p_start)};
static const double eha_u_start[EHA_NU > 0 ? EHA_NU : 1] = {_c_array(m.u_start)};
static const double eha_x_nominal[EHA_NX > 0 ? EHA_NX : 1] = {_c_array(m.x_nominal)};
static const double eha_solver_start[EHA_SOLVER_N] = {_c_array(m.solver_start)};
static const eha_var_t eha_vars[EHA_NVARS] = {{
{rows}
}};
#endif
""")


def _cstr(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def write_model_description(m: FakeModel, path: Path) -> None:
    x0, z0 = m.start_values()
    lines = []
    vars_ = m.variables()
    index_of = {}  # 1-based ScalarVariable index
    for i, (n, k, j) in enumerate(vars_):
        index_of[(k, j)] = i + 1
    outputs, derivs = [], []
    for i, (n, k, j) in enumerate(vars_):
        nm = quoteattr(n)
        if k == KIND_PARAM:
            attr, real = 'causality="parameter" variability="fixed" initial="exact"', f'start="{float(m.p_start[j])!r}"'
        elif k == KIND_SOLVER:
            attr, real = 'causality="parameter" variability="fixed" initial="exact"', f'start="{float(m.solver_start[j])!r}"'
        elif k == KIND_INPUT:
            attr, real = 'causality="input" variability="continuous"', f'start="{float(m.u_start[j])!r}"'
        elif k == KIND_STATE:
            attr, real = 'causality="local" variability="continuous" initial="exact"', f'start="{x0[j]!r}"'
        elif k == KIND_DERIV:
            attr, real = 'causality="local" variability="continuous" initial="calculated"', \
                f'derivative="{index_of[(KIND_STATE, j)]}"'
            derivs.append(i + 1)
        elif k == KIND_OUTPUT:
            attr, real = 'causality="output" variability="continuous" initial="calculated"', ""
            outputs.append(i + 1)
        else:
            attr, real = 'causality="local" variability="discrete" initial="exact"', f'start="{z0[j]!r}"'
        lines.append(f'    <ScalarVariable name={nm} valueReference="{i}" {attr}><Real {real}/></ScalarVariable>')
    unknowns = lambda idx: "\n".join(f'      <Unknown index="{i}"/>' for i in idx)  # noqa: E731
    ms = ""
    if outputs:
        ms += f"    <Outputs>\n{unknowns(outputs)}\n    </Outputs>\n"
    if derivs:
        ms += f"    <Derivatives>\n{unknowns(derivs)}\n    </Derivatives>\n"
    if outputs or derivs:
        ms += f"    <InitialUnknowns>\n{unknowns(sorted(outputs + derivs))}\n    </InitialUnknowns>\n"
    path.write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{m.name}" guid="{m.guid}"
    generationTool="tests/fake_fmu.py" numberOfEventIndicators="0" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="{m.name}" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="false"
      providesDirectionalDerivative="false"/>
  <LogCategories>
    <Category name="logStatusError"/>
    <Category name="logAll"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="0.05" stepSize="0.001"/>
  <ModelVariables>
{chr(10).join(lines)}
  </ModelVariables>
  <ModelStructure>
{ms}  </ModelStructure>
</fmiModelDescription>
""")


WRAPPER_SOURCES = ("fmi2_wrapper.c", "solver.c")
CFLAGS = ["-std=c99", "-O2", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra"]


def generate_sources(m: FakeModel, src_dir: Path) -> None:
    """model_funcs.c/.h, model_data.h and the wrapper sources in src_dir."""
    src_dir.mkdir(parents=True, exist_ok=True)
    cwd = os.getcwd()
    try:
        os.chdir(src_dir)
        g = ca.CodeGenerator("model_funcs.c", {"with_header": True})
        for f in m.funcs().values():
            g.add(f)
        g.generate()
    finally:
        os.chdir(cwd)
    write_model_data(m, src_dir / "model_data.h")
    for f in WRAPPER_SOURCES + ("solver.h", "eha_model.h"):
        (src_dir / f).write_bytes((C_DIR / f).read_bytes())


def compile_shared(src_dir: Path, out: Path, extra=()) -> str:
    """Compile the FMU's shared library; returns gcc's diagnostics (warnings)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = ["gcc", *CFLAGS, *extra, "-shared", f"-I{FMI_HEADERS}", f"-I{src_dir}",
           *[str(src_dir / f) for f in WRAPPER_SOURCES], str(src_dir / "model_funcs.c"),
           "-o", str(out), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"gcc failed:\n{' '.join(cmd)}\n{r.stderr}")
    return r.stderr


def wrapper_warnings(src_dir: Path) -> str:
    """gcc -Wall -Wextra diagnostics of the wrapper sources alone (the generated code is
    CasADi's and not held to that standard)."""
    msgs = []
    for f in WRAPPER_SOURCES:
        r = subprocess.run(["gcc", *CFLAGS, "-Wpedantic", "-c", f"-I{FMI_HEADERS}", f"-I{src_dir}",
                            str(src_dir / f), "-o", os.devnull], capture_output=True, text=True)
        msgs.append(r.stderr)
        if r.returncode != 0:
            raise RuntimeError(r.stderr)
    return "".join(msgs)


def build_fmu(m: FakeModel, out_dir: Path) -> Path:
    """Build out_dir/<name>.fmu (with sources/) and return its path."""
    out_dir = Path(out_dir)
    work = out_dir / f"{m.name}_build"
    src = work / "sources"
    generate_sources(m, src)
    lib = work / "binaries" / "linux64" / f"{m.name}.so"
    compile_shared(src, lib)
    write_model_description(m, work / "modelDescription.xml")
    fmu = out_dir / f"{m.name}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(work / "modelDescription.xml", "modelDescription.xml")
        z.write(lib, f"binaries/linux64/{m.name}.so")
        for f in sorted(src.iterdir()):
            z.write(f, f"sources/{f.name}")
    return fmu


def bench_dostep(fmu_build_dir: Path, m: FakeModel, n_steps: int, dt: float, input_name: str,
                 base: float, amp: float, output_name: str) -> float:
    """C-side cost in microseconds of set input + doStep + get output (square-wave input),
    measured with the driver of eha_cosim/build/cdriver.py."""
    u = np.array([[base + amp * (1.0 if (k // 7) % 2 else -1.0)] for k in range(n_steps)])
    data = fmu_build_dir / "bench.bin"
    write_data(data, [], [], [m.vr[input_name]], [m.vr[output_name]], u, dt)
    lib = fmu_build_dir / "binaries" / "linux64" / f"{m.name}.so"
    return c_cost(compile_driver(fmu_build_dir), lib, m.guid, data, repeats=1)
