"""The input signals of a scenario as one small FMU (FMI 2.0 co-simulation, C, gcc).

``export-fmu`` puts it into the container FMU, where its outputs drive the scenario's
inputs (:mod:`eha_cosim.exchange.container`). The FMU's code is model independent
(``c/sources_fmu.c``); what a scenario adds is ``sources_data.h``: one initializer per
signal, every number written as a C hexadecimal float (exact), a table's points
included (the CSV a table reads is packed in this way: the FMU needs no file).

Each signal is computed in closed form, with the formulas of
:mod:`eha_cosim.scenario.signals`, at the communication points ``t0 + k*step`` our master
uses, so the container feeds what the master feeds. Supported: the scenario's signal
types (``SUPPORTED``); anything else (e.g. a Python function given through the API) is an
:class:`~eha_cosim.errors.InputError` naming the input.

Compiled as the builder compiles its FMUs (``eha_cosim.fmubuild.fmu.CFLAGS``, the FMI
headers fmpy ships), for linux64; ``sources/`` holds the C to rebuild it elsewhere.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..scenario.signals import Chirp, Constant, Ramp, Signal, Sine, Square, Step, Table

__all__ = ["SourceSpec", "build_sources_fmu", "SUPPORTED", "MODEL_IDENTIFIER", "USE_EXTERNAL_ONE"]

MODEL_IDENTIFIER = "eha_sources"
#: prefix of the Boolean parameter that gives one input from outside: use_external.<input>
USE_EXTERNAL_ONE = "use_external."
C_FILE = Path(__file__).parent / "c" / "sources_fmu.c"
_KIND: dict[type[Signal], str] = {
    Constant: "SRC_CONSTANT",
    Step: "SRC_STEP",
    Ramp: "SRC_RAMP",
    Square: "SRC_SQUARE",
    Sine: "SRC_SINE",
    Chirp: "SRC_CHIRP",
    Table: "SRC_TABLE",
}
#: the signal types the sources FMU computes (the scenario's own)
SUPPORTED = tuple(c.kind for c in _KIND)


@dataclass(frozen=True)
class SourceSpec:
    """One output of the sources FMU: ``name`` (the driven input's scenario name), its
    signal and the unit of the driven input."""

    name: str
    signal: object
    unit: str | None = None


def _hex(x: float) -> str:
    x = float(x)
    if not math.isfinite(x):
        raise InputError(f"signal value {x!r}: expected a finite number")
    return float.hex(x)


def _initializer(i: int, spec: SourceSpec) -> tuple[str, list[str]]:
    """(the C initializer of signal i, the arrays it needs)."""
    s = spec.signal
    kind = _KIND.get(type(s)) if isinstance(s, Signal) else None
    if kind is None:
        what = (
            f"a {type(s).__name__} signal"
            if isinstance(s, Signal)
            else f"a {type(s).__name__} (not a scenario signal)"
        )
        raise InputError(
            f"input '{spec.name}': {what} cannot be carried inside the FMU; supported "
            f"signals: {', '.join(SUPPORTED)} (give it as a 'table' signal to tabulate it)"
        )
    f: dict[str, str] = {"kind": kind}
    arrays: list[str] = []
    if isinstance(s, Constant):
        f["value"] = _hex(s.value)
    elif isinstance(s, Step):
        f.update(value=_hex(s.height), start=_hex(s.time), offset=_hex(s.offset))
    elif isinstance(s, Ramp):
        f.update(offset=_hex(s.offset), start=_hex(s.start), slope=_hex(s.slope))
        if s.duration is not None and s.height is not None:
            f.update(value=_hex(s.height), duration=_hex(s.duration), has_duration="1")
    elif isinstance(s, (Square, Sine)):
        f.update(
            value=_hex(s.amplitude),
            frequency=_hex(s.frequency),
            offset=_hex(s.offset),
            start=_hex(s.start),
        )
        if s.stop is not None:
            f.update(stop=_hex(s.stop), has_stop="1")
        if isinstance(s, Square):
            f["duty"] = _hex(s.duty)
        else:
            f["phase"] = _hex(s.phase)
    elif isinstance(s, Chirp):
        f.update(
            value=_hex(s.amplitude),
            frequency=_hex(s.f0),
            f1=_hex(s.f1),
            duration=_hex(s.duration),
            start=_hex(s.start),
            offset=_hex(s.offset),
            logarithmic="1" if s.method == "logarithmic" else "0",
        )
    elif isinstance(s, Table):
        t, v = s.points
        arrays.append(f"static const double SRC_T{i}[{t.size}] = {{{', '.join(map(_hex, t))}}};")
        arrays.append(f"static const double SRC_V{i}[{v.size}] = {{{', '.join(map(_hex, v))}}};")
        f.update(n=str(t.size), t=f"SRC_T{i}", v=f"SRC_V{i}")
    body = ", ".join(f".{k} = {val}" for k, val in f.items())
    return f"    {{{body}}}, /* {spec.name} */", arrays


def _data_h(specs: list[SourceSpec], step: float, guid: str, u_start: list[float]) -> str:
    rows, arrays = [], []
    for i, sp in enumerate(specs):
        try:
            row, arr = _initializer(i, sp)
        except InputError as e:
            if e.message.startswith("input '"):
                raise
            raise InputError(f"input '{sp.name}': {e.message}") from None
        rows.append(row)
        arrays.extend(arr)
    n = len(specs)
    return "\n".join(
        [
            "/* generated by eha-cosim export-fmu (eha_cosim/exchange/sources.py) */",
            f'#define SRC_GUID "{guid}"',
            f"#define SRC_N {n}",
            f"#define SRC_GRID_STEP {_hex(step)} /* the container's fixed step: {step!r} s */",
            *arrays,
            f"static const double SRC_U_START[{max(n, 1)}] = "
            f"{{{', '.join(map(_hex, u_start)) or '0'}}};",
            f"static const src_signal SRC_SIGNALS[{max(n, 1)}] = {{",
            *(rows or ["    {0}"]),
            "};",
            "",
        ]
    )


def _model_description(
    specs: list[SourceSpec], step: float, start: float, stop: float, guid: str, u_start
) -> bytes:
    from lxml import etree

    n = len(specs)
    root = etree.Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName="InputSources",
        guid=guid,
        description="the scenario's input signals (eha-cosim export-fmu)",
        generationTool="eha-cosim export-fmu",
        variableNamingConvention="flat",
        numberOfEventIndicators="0",
    )
    etree.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=MODEL_IDENTIFIER,
        canHandleVariableCommunicationStepSize="true",
        canBeInstantiatedOnlyOncePerProcess="false",
        canNotUseMemoryManagementFunctions="false",
        canGetAndSetFMUstate="false",
        canSerializeFMUstate="false",
        providesDirectionalDerivative="false",
    )
    units = sorted({sp.unit for sp in specs if sp.unit})
    if units:
        ud = etree.SubElement(root, "UnitDefinitions")
        for u in units:
            etree.SubElement(ud, "Unit", name=u)
    etree.SubElement(
        root, "DefaultExperiment", startTime=repr(start), stopTime=repr(stop), stepSize=repr(step)
    )
    mv = etree.SubElement(root, "ModelVariables")

    def real(name, vr, causality, description, unit, start=None):
        sv = etree.SubElement(
            mv,
            "ScalarVariable",
            name=name,
            valueReference=str(vr),
            description=description,
            causality=causality,
            variability="continuous",
        )
        r = etree.SubElement(sv, "Real")
        if unit:
            r.set("unit", unit)
        if start is not None:
            r.set("start", repr(float(start)))

    for i, sp in enumerate(specs):
        real(
            sp.name,
            i,
            "output",
            f"the scenario's signal {sp.signal!r} (the external input when use_external_inputs "
            f"or {USE_EXTERNAL_ONE}{sp.name})",
            sp.unit,
        )
    for i, sp in enumerate(specs):
        real(
            f"external.{sp.name}",
            n + i,
            "input",
            f"the value {sp.name} takes when use_external_inputs or {USE_EXTERNAL_ONE}{sp.name} is true",
            sp.unit,
            u_start[i],
        )
    sv = etree.SubElement(
        mv,
        "ScalarVariable",
        name="use_external_inputs",
        valueReference="0",
        description="false: the outputs are the scenario's signals; true: the external inputs",
        causality="parameter",
        variability="fixed",
        initial="exact",
    )
    etree.SubElement(sv, "Boolean", start="false")
    for i, sp in enumerate(specs):
        sv = etree.SubElement(
            mv,
            "ScalarVariable",
            name=f"{USE_EXTERNAL_ONE}{sp.name}",
            valueReference=str(1 + i),
            description=f"true: {sp.name} is external.{sp.name} whatever use_external_inputs",
            causality="parameter",
            variability="fixed",
            initial="exact",
        )
        etree.SubElement(sv, "Boolean", start="false")
    ms = etree.SubElement(root, "ModelStructure")
    if n:
        o = etree.SubElement(ms, "Outputs")
        iu = etree.SubElement(ms, "InitialUnknowns")
        for i in range(n):
            # index = position in ModelVariables (1-based); output i feeds through from input i
            etree.SubElement(o, "Unknown", index=str(i + 1), dependencies=str(n + i + 1))
            etree.SubElement(iu, "Unknown", index=str(i + 1), dependencies=str(n + i + 1))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def build_sources_fmu(
    specs: list[SourceSpec],
    out_path: str | Path,
    *,
    step: float,
    start_time: float = 0.0,
    stop_time: float = 1.0,
    input_start: Mapping[str, float] | None = None,
) -> Path:
    """Write the sources FMU of ``specs`` (outputs in that order) to ``out_path``.

    ``step``: the grid the signals are evaluated on (the container's fixed step);
    ``input_start``: start values of the external inputs (default: each signal at
    ``start_time``). Raises InputError for a signal it cannot carry, BuildError if gcc
    fails."""
    from ..fmubuild.errors import BuildError
    from ..fmubuild.fmu import CFLAGS, LDFLAGS, fmi_headers_dir

    specs = list(specs)
    if not (step > 0 and math.isfinite(step)):
        raise InputError(f"sources FMU: step {step!r}: expected a positive time in s")
    names = [sp.name for sp in specs]
    if len(set(names)) != len(names):
        raise InputError(f"sources FMU: duplicate input names in {names}")
    guid = "{" + str(uuid.uuid4()) + "}"
    u_start = []
    for sp in specs:
        if input_start and sp.name in input_start:
            u_start.append(float(input_start[sp.name]))
        elif callable(sp.signal):
            u_start.append(float(sp.signal(start_time)))
        else:
            u_start.append(0.0)
    header = _data_h(specs, step, guid, u_start)  # raises InputError on an unsupported signal
    if shutil.which("gcc") is None:
        raise BuildError("gcc not found: the input sources FMU is compiled with gcc")
    out_path = Path(out_path)
    with tempfile.TemporaryDirectory(prefix="eha_sources_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        (src / "sources_data.h").write_text(header)
        shutil.copyfile(C_FILE, src / C_FILE.name)
        so = Path(tmp) / f"{MODEL_IDENTIFIER}.so"
        cmd = [
            "gcc",
            *CFLAGS,
            *LDFLAGS,
            f"-I{fmi_headers_dir()}",
            f"-I{src}",
            str(src / C_FILE.name),
            "-o",
            str(so),
            "-lm",
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise BuildError("gcc failed compiling the input sources FMU:\n" + proc.stderr[-4000:])
        md = _model_description(specs, step, start_time, stop_time, guid, u_start)
        # written complete next to the sources, then moved: no half-written FMU at out_path
        tmp_fmu = Path(tmp) / "out.fmu"
        with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", md)
            z.write(so, f"binaries/linux64/{MODEL_IDENTIFIER}.so")
            for f in sorted(src.iterdir()):
                z.write(f, f"sources/{f.name}")
        out_path.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(tmp_fmu), out_path)
    return out_path
