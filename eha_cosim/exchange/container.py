"""``eha-cosim export-fmu``: the coupled system of a scenario as one container FMU.

    eha-cosim export-fmu scenarios/step_inertia.yaml out/StepInertia.fmu

Built with fmpy's container FMU (``fmpy.container_fmu``: a prebuilt FMI 2.0/3.0 shared
library that loads the nested FMUs from ``resources/<name>/`` and couples them as
``resources/container.json`` says). We write the configuration with fmpy's own
:class:`~fmpy.container_fmu.config.Configuration` / ``create_container_fmu``.

What the container does (read in fmpy's sources, native/container-fmu): every
``fixedStepSize`` it calls ``doStep(t, h)`` on every component, then copies each
connection's source output to its destination input, in the order of the connections
(a Jacobi exchange; with no output of ours depending directly on a coupled input the
order does not matter). A container ``doStep(t, H)`` runs ``H / fixedStepSize`` such
steps, so communication steps must be multiples of the fixed step. Before
``exitInitializationMode`` the connections are copied once (initial outputs reach the
inputs, e.g. ``LoadBench.x_start`` reaches ``Controller.x_meas``). All components run
at the fixed step: the scenario's ``step_multiples`` cannot be expressed (the
Controller FMU samples itself at ``Ts`` anyway); the equivalent master run is
:class:`~eha_cosim.master.Jacobi` at the same step with no step multiples.

That exchange is often unstable at the scenario's own step (a stiff hydraulic coupling
held for a whole step), so the export runs the container it wrote in fmpy against the
scenario's run and halves the step until they agree (:func:`export_container`,
docs/exchange.md).

The container's variables (FMI 2.0, value reference 0 = time as the container requires):
the scenario's driven inputs and every recorded output under their scenario names
(``Controller.x_ref``, ``LoadBench.x``, ...), and the scenario's parameters as
parameters whose start values are the scenario's values (so the container reproduces
the scenario with no start values given, and an importer can still change them).

The scenario's input signals are inside too: one more component, ``InputSources``
(:mod:`.sources`, a small C FMU generated for the scenario), whose outputs are connected
to the driven inputs like any other connection. The container's input ``Controller.x_ref``
is mapped to that component's ``external.Controller.x_ref``, and the Boolean parameter
``use_external_inputs`` (default false) selects what the component passes on: the
scenario's signal, or the value given to the container's input; ``use_external.<input>``
(e.g. ``use_external.LoadBench.T_ext``) does so for that input alone, the others keeping
the scenario's signals. Given values therefore
reach the FMU they drive one fixed step later (after the next exchange), like every
coupled value in this Jacobi container; with ``use_external_inputs`` false they are
ignored.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from .sources import USE_EXTERNAL_ONE, SourceSpec, build_sources_fmu

__all__ = [
    "CONTAINER_TOLERANCE",
    "ContainerExport",
    "container_errors",
    "export_container",
    "export_container_fmu",
    "container_system",
    "CONTAINER_DEFAULT_OUTPUTS",
    "SOURCES_COMPONENT",
    "USE_EXTERNAL",
    "USE_EXTERNAL_ONE",
]

#: the container's component that carries the scenario's input signals
SOURCES_COMPONENT = "InputSources"
#: the container's Boolean parameter: true = the inputs follow the values given to them
USE_EXTERNAL = "use_external_inputs"


def _var_type(md, name: str) -> str:
    """The type of variable ``name`` of a model description (fmpy's spelling)."""
    for v in md.modelVariables:
        if v.name == name:
            return v.type
    raise InputError(f"no variable {name!r} in {md.modelName}")


#: outputs the container exposes besides the scenario's record list (when the system has them)
CONTAINER_DEFAULT_OUTPUTS = (
    "LoadBench.x",
    "LoadBench.x_lvdt",
    "LoadBench.v",
    "LoadBench.F_ex",
    "Controller.u_cmd",
    "Servomotor.w",
    "Servomotor.i",
    "Hydraulics.p_a",
    "Hydraulics.p_b",
    "Hydraulics.p_acc",
    "Hydraulics.F_hyd",
    "Hydraulics.T_pump",
)


#: a container is accepted when every output it shares with the scenario's own run is
#: within this rms error, as a share of that output's range in the run.  The container is
#: another coupling (Jacobi, held inputs, every FMU at one step) and cannot equal the
#: scenario's master; what the check catches is its exchange going unstable, which shows
#: as errors of tens to thousands of percent (step_inertia at its 0.5 ms: p_b 52 %;
#: open_loop_square_alone at its 0.1 ms: p_a 13 500 %), against 1-3 % at the steps
#: where it settles (docs/exchange.md).
CONTAINER_TOLERANCE = 0.05
#: with no ``step`` given: the scenario's step, then halved up to this many times
STEP_HALVINGS = 6


@dataclass(frozen=True)
class ContainerExport:
    """What :func:`export_container` wrote and how it was checked."""

    path: Path
    step: float  # the container's fixed coupling step [s]
    #: output -> rms error against the scenario's run / that output's range (empty:
    #: unchecked, or no output moves in the scenario's run)
    errors: dict[str, float] = field(default_factory=dict)
    #: the steps tried before and rejected: (step [s], worst output, its error)
    rejected: list[tuple[float, str, float]] = field(default_factory=list)
    verified: bool = False  # run against the scenario's run (False: --no-verify)

    @property
    def worst(self) -> tuple[str, float] | None:
        """The output farthest from the scenario's run, and its error (None: unchecked)."""
        return _worst(self.errors)


def _worst(errors: dict[str, float]) -> tuple[str, float] | None:
    if not errors:
        return None
    k = max(errors, key=lambda n: errors[n])
    return k, errors[k]


def export_container_fmu(scenario, out_path, **options: Any) -> Path:
    """Write the scenario's co-simulation system as a container FMU (FMI 2.0 CS, or
    FMI 3.0 CS with ``fmi_version=3``: the same container library, FMI 3 entry points);
    returns its path.  The options are :func:`export_container`'s."""
    return export_container(scenario, out_path, **options).path


def export_container(
    scenario,
    out_path,
    *,
    step: float | None = None,
    fmu_overrides=None,
    outputs=None,
    model_name: str | None = None,
    parallel: bool = False,
    fmi_version: int = 2,
    verify: bool = True,
) -> ContainerExport:
    """Write the container FMU and check it: ``verify`` runs the written container in
    fmpy (``simulate_fmu``, the scenario's signals inside) and compares every output it
    shares with the scenario's own run (``eha-cosim run``); one off by more than
    :data:`CONTAINER_TOLERANCE` of its range is rejected.  With no ``step`` the
    scenario's master step is tried first, then halved (up to :data:`STEP_HALVINGS`
    times) until the container agrees; a given ``step`` is checked alone.  Nothing is
    written when no step agrees (an :class:`InputError` with the errors measured)."""
    from ..runner import load_scenario
    from ..runner.core import DEFAULT_STEP, build_system, run_scenario
    from ..scenario import Scenario

    if fmi_version not in (2, 3):
        raise InputError(f"fmi_version {fmi_version!r}: expected 2 or 3")
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    where = str(sc.path) if sc.path else None
    sysd = build_system(sc, fmu_overrides=fmu_overrides)
    if sysd.monolithic:
        raise InputError("export-fmu: the system is already one FMU", where)
    h0 = float(
        step
        if step is not None
        else (sc.master.step if sc.master.step is not None else DEFAULT_STEP)
    )
    out_path = Path(out_path)
    options = dict(
        outputs=outputs,
        model_name=model_name or out_path.stem,
        parallel=parallel,
        fmi_version=fmi_version,
    )
    if not verify:
        return ContainerExport(_write_container(sc, sysd, h0, out_path, **options), h0)
    ref = run_scenario(sc, write_files=False, plots=False, fmu_overrides=fmu_overrides)
    if not ref.complete:
        raise InputError(
            f"export-fmu: the scenario's own run ended '{ref.status}' "
            f"({ref.result.meta.get('message', '')}); there is nothing to check the "
            "container against (--no-verify writes it unchecked)",
            where,
        )
    steps = [h0] if step is not None else [h0 / 2**k for k in range(STEP_HALVINGS + 1)]
    work = Path(tempfile.mkdtemp(prefix="eha_container_check_"))
    rejected: list[tuple[float, str, float]] = []
    try:
        for h in steps:
            trial = _write_container(sc, sysd, h, work / f"{out_path.stem}.fmu", **options)
            errors = container_errors(trial, ref.result)
            worst = _worst(errors)
            if worst is None or worst[1] <= CONTAINER_TOLERANCE:
                out_path.parent.mkdir(parents=True, exist_ok=True)
                shutil.move(str(trial), out_path)
                return ContainerExport(out_path, h, errors, rejected, verified=True)
            rejected.append((h, *worst))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    tried = "; ".join(f"{h:g} s: {k} {e:.0%}" for h, k, e in rejected)
    raise InputError(
        "export-fmu: the container (Jacobi exchange, every FMU at one fixed step) does not "
        "reproduce the scenario's run within "
        f"{CONTAINER_TOLERANCE:.0%} rms of each output's range at any step tried ({tried}); "
        + ("try a smaller --step" if step is not None else "give a smaller --step")
        + ", or --no-verify to write it unchecked",
        where,
    )


def container_errors(fmu_path, reference) -> dict[str, float]:
    """The rms error of each output of container ``fmu_path`` (run by
    ``fmpy.simulate_fmu`` with no settings: its own inputs and DefaultExperiment) that
    ``reference`` (a :class:`~eha_cosim.results.Result` of the same scenario) also holds
    and that moves there, as a share of that output's range in ``reference``; the
    reference is interpolated on the container's time grid.  A non-finite output is an
    infinite error.  Empty when no shared output moves (nothing to check by)."""
    import fmpy
    import numpy as np
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path), validate=False)
    names = [
        v.name
        for v in md.modelVariables
        if v.causality == "output"
        and v.name in reference.signals
        and np.ptp(reference.signals[v.name]) > 0
    ]
    if not names:
        return {}
    got = fmpy.simulate_fmu(str(fmu_path), output=names)
    out = {}
    for n in names:
        y = np.asarray(reference.signals[n], float)
        e = got[n] - np.interp(got["time"], reference.time, y)
        rms = float(np.sqrt(np.mean(e * e)))
        out[n] = rms / float(np.ptp(y)) if np.isfinite(rms) else math.inf
    return out


def _write_container(
    sc, sysd, h: float, out_path: Path, *, outputs, model_name: str, parallel, fmi_version
) -> Path:
    """The container FMU of ``sysd`` (the scenario's system) at fixed step ``h``, written
    to ``out_path`` (moved into place when complete)."""
    import attrs
    from fmpy import read_model_description
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import (
        CoSimulation,
        DefaultExperiment,
        ModelDescription,
        ModelVariable,
    )

    name = model_name  # the container's modelName
    work = Path(tempfile.mkdtemp(prefix="eha_container_"))
    try:
        comps = {}
        mds = {}
        for f, path in sysd.fmus.items():
            # the container looks for resources/<file stem>/: give each component its own name
            dst = work / "src" / f"{f}.fmu"
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, dst)
            mds[f] = read_model_description(str(dst), validate=False)
            comps[f] = Component(name=f, filename=dst, modelDescription=mds[f])
        src_comp = None
        if sc.inputs:
            # the scenario's signals as one more component, whose outputs drive the inputs
            if SOURCES_COMPONENT in sysd.fmus:
                raise InputError(
                    f"export-fmu: the system has an FMU named {SOURCES_COMPONENT!r}, the name "
                    "of the container's input sources",
                    str(sc.path) if sc.path else None,
                )
            specs = []
            for k, sig in sc.inputs.items():
                f, v = sysd.resolve(k)
                t = _var_type(mds[f], v)
                if t not in ("Real", "Float64"):
                    raise InputError(
                        f"input '{k}': a {t} input cannot be driven by the container's "
                        "sources (Real inputs only)",
                        str(sc.path) if sc.path else None,
                    )
                specs.append(SourceSpec(k, sig, sysd.info(f).unit(v)))
            dst = work / "src" / f"{SOURCES_COMPONENT}.fmu"
            try:
                build_sources_fmu(
                    specs, dst, step=h, start_time=sc.start_time, stop_time=sc.stop_time
                )
            except InputError as e:
                raise e.with_location(str(sc.path) if sc.path else None, None, None) from None
            mds[SOURCES_COMPONENT] = read_model_description(str(dst), validate=False)
            src_comp = Component(
                name=SOURCES_COMPONENT, filename=dst, modelDescription=mds[SOURCES_COMPONENT]
            )
            comps[SOURCES_COMPONENT] = src_comp
        var = {f: {v.name: v for v in md.modelVariables} for f, md in mds.items()}
        # connections: reverse Gauss-Seidel order (sources read before the FMU they feed)
        order = list(reversed(sysd.gauss_seidel_order()))
        conns = []
        for k in sc.inputs:
            f, v = sysd.resolve(k)
            conns.append(
                Connection(
                    startElement=src_comp,
                    startConnectors=[attrs.evolve(var[SOURCES_COMPONENT][k], type="Float64")],
                    endElement=comps[f],
                    endConnectors=[attrs.evolve(var[f][v], type="Float64")],
                )
            )
        for f in order:
            for c in sysd.connections:
                if c.src_fmu == f:
                    # fmpy's write_configuration copies the connector's type as is; the container
                    # expects FMI 3 type names (Float64) also for FMI 2 components ("Real")
                    sv = attrs.evolve(var[c.src_fmu][c.src_var], type="Float64")
                    dv = attrs.evolve(var[c.dst_fmu][c.dst_var], type="Float64")
                    conns.append(
                        Connection(
                            startElement=comps[c.src_fmu],
                            startConnectors=[sv],
                            endElement=comps[c.dst_fmu],
                            endConnectors=[dv],
                        )
                    )
        token = "{" + str(uuid.uuid4()) + "}"
        mvs = [
            ModelVariable(
                name="time",
                type="Real",
                causality="independent",
                variability="continuous",
                description="simulation time",
            )
        ]
        mappings = {}

        def add(ext, causality, start=None, variability=None, description=None):
            f, v = sysd.resolve(ext)
            src = var[f][v]
            mv = ModelVariable(
                name=ext,
                type="Real" if src.type in ("Real", "Float64") else src.type,
                causality=causality,
                variability=variability or ("fixed" if causality == "parameter" else "continuous"),
                description=description or src.description,
            )
            mv.unit = sysd.info(f).unit(v)
            if causality == "parameter":
                mv.initial = "exact"
            if start is not None:
                mv.start = (
                    str(start) if not isinstance(start, bool) else ("true" if start else "false")
                )
            elif causality in ("input", "parameter") and src.start is not None:
                mv.start = str(src.start)
            mvs.append(mv)
            mappings[mv] = [(comps[f], src)]
            return mv

        for k, sig in sc.inputs.items():
            f, v = sysd.resolve(k)
            mv = add(
                k,
                "input",
                start=float(sig(sc.start_time)),
                description=f"{var[f][v].description or k}; the scenario's {sig!r} (SI) drives "
                f"it unless {USE_EXTERNAL} or {USE_EXTERNAL_ONE}{k} is true, then the value given "
                "here does, one fixed step later",
            )
            # a value set goes to the source only, which passes it on when one of the
            # use_external switches is true: through the connection, one fixed step later
            mappings[mv] = [(src_comp, var[SOURCES_COMPONENT][f"external.{k}"])]
        for k, val in sc.parameters.items():
            f, v, mv = sysd.check_name(k, "parameter")
            if mv.causality == "input":
                continue
            add(k, "parameter", start=val)
        if src_comp is not None:
            mv = ModelVariable(
                name=USE_EXTERNAL,
                type="Boolean",
                causality="parameter",
                variability="fixed",
                description="false (default): the scenario's input signals, carried inside, drive "
                "the inputs; true: the values given to the inputs do",
            )
            mv.initial = "exact"
            mv.start = "false"
            mvs.append(mv)
            mappings[mv] = [(src_comp, var[SOURCES_COMPONENT][USE_EXTERNAL])]
            for k in sc.inputs:
                one = f"{USE_EXTERNAL_ONE}{k}"
                mv = ModelVariable(
                    name=one,
                    type="Boolean",
                    causality="parameter",
                    variability="fixed",
                    description=f"true: the value given to {k} drives it (one fixed step later), "
                    f"whatever {USE_EXTERNAL}; false (default): as {USE_EXTERNAL} says",
                )
                mv.initial = "exact"
                mv.start = "false"
                mvs.append(mv)
                mappings[mv] = [(src_comp, var[SOURCES_COMPONENT][one])]
        want = (
            list(outputs)
            if outputs is not None
            else list(CONTAINER_DEFAULT_OUTPUTS) + list(sc.record)
        )
        seen = {m.name for m in mvs}
        for k in want:
            if k in seen:
                continue
            try:
                f, v = sysd.resolve(k)
            except InputError:
                continue
            src = var.get(f, {}).get(v)
            if src is None or src.causality != "output":
                continue
            add(k, "output")
            seen.add(k)
        md = ModelDescription(
            fmiVersion=f"{fmi_version}.0",
            modelName=name,
            instantiationToken=token,
            generationTool="eha-cosim export-fmu (fmpy container FMU)",
            description=f"container FMU of scenario '{sc.name}': {', '.join(sysd.fmus)} "
            f"coupled every {h:g} s (Jacobi)",
            variableNamingConvention="flat",
        )
        md.coSimulation = CoSimulation(modelIdentifier="container_fmu")
        md.coSimulation.canHandleVariableCommunicationStepSize = True
        md.coSimulation.fixedInternalStepSize = h
        md.defaultExperiment = DefaultExperiment(
            startTime=str(sc.start_time), stopTime=str(sc.stop_time), stepSize=str(h)
        )
        md.modelVariables = mvs
        cfg = Configuration(
            parallelDoStep=parallel,
            modelDescription=md,
            components=list(comps.values()),
            connections=conns,
            variableMappings=mappings,
        )
        unzip = work / "unzip"
        unzip.mkdir()
        tmp_fmu = work / "out.fmu"
        create_container_fmu(cfg, unzip, tmp_fmu)
        # direct feedthrough of the container: output <- driven input of the same FMU
        ft = {}
        for m in mvs:
            if m.causality != "output":
                continue
            f, v = sysd.resolve(m.name)
            # (none when the sources carry the inputs: they reach the FMUs a step later)
            ft[m.name] = [
                k
                for k in (sc.inputs if src_comp is None else ())
                if sysd.resolve(k)[0] == f and sysd.info(f).feedthrough(v, [sysd.resolve(k)[1]])
            ]
        _write_md(tmp_fmu, md, mvs, ft, fmi_version)
        out_path.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(tmp_fmu), out_path)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out_path


def _write_md(fmu: Path, md, mvs, feedthrough: dict, version: int = 2):
    """Replace the modelDescription.xml fmpy wrote (its FMI 2.0 writer puts no units or
    start values in ``<Real>`` and no ModelStructure) by a complete one; value references
    stay the container's (0 = time, then the variables in order)."""
    import zipfile

    from lxml import etree

    with zipfile.ZipFile(fmu) as z:
        items = {n: z.read(n) for n in z.namelist()}
    if version == 3:
        return _write_fmi3_md(fmu, md, mvs, feedthrough, items)
    cs = md.coSimulation
    root = etree.Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName=md.modelName,
        guid=md.instantiationToken,
        description=md.description or "",
        generationTool=md.generationTool or "",
        variableNamingConvention="flat",
        numberOfEventIndicators="0",
    )
    etree.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=cs.modelIdentifier,
        canHandleVariableCommunicationStepSize="true",
        canNotUseMemoryManagementFunctions="true",
    )
    _add_units_and_experiment(root, md, mvs)
    mvx = etree.SubElement(root, "ModelVariables")
    index = {}
    for i, m in enumerate(mvs):
        sv = etree.SubElement(mvx, "ScalarVariable", name=m.name, valueReference=str(i))
        if m.description:
            sv.set("description", m.description)
        sv.set("causality", m.causality)
        sv.set("variability", m.variability)
        if m.causality == "parameter":
            sv.set("initial", "exact")
        r = etree.SubElement(
            sv, m.type if m.type in ("Real", "Integer", "Boolean", "String") else "Real"
        )
        if m.unit:
            r.set("unit", m.unit)
        if m.start is not None and m.causality in ("input", "parameter"):
            r.set("start", str(m.start))
        index[m.name] = i + 1
    ms = etree.SubElement(root, "ModelStructure")
    outs = [m for m in mvs if m.causality == "output"]
    if outs:
        o = etree.SubElement(ms, "Outputs")
        iu = etree.SubElement(ms, "InitialUnknowns")
        for m in outs:
            deps = " ".join(str(index[d]) for d in feedthrough.get(m.name, ()) if d in index)
            etree.SubElement(o, "Unknown", index=str(index[m.name]), dependencies=deps)
            etree.SubElement(iu, "Unknown", index=str(index[m.name]))
    _rezip(fmu, items, root)


def _add_units_and_experiment(root, md, mvs):
    """<UnitDefinitions> (the units the variables use) and the container's <DefaultExperiment>:
    the same elements, in the same place, in an FMI 2.0 and an FMI 3.0 model description."""
    from lxml import etree

    units = sorted({m.unit for m in mvs if m.unit})
    if units:
        ud = etree.SubElement(root, "UnitDefinitions")
        for u in units:
            etree.SubElement(ud, "Unit", name=u)
    de = md.defaultExperiment
    etree.SubElement(
        root,
        "DefaultExperiment",
        startTime=str(de.startTime),
        stopTime=str(de.stopTime),
        stepSize=str(de.stepSize),
    )


def _rezip(fmu, items, root):
    import zipfile

    from lxml import etree

    items["modelDescription.xml"] = etree.tostring(
        root, xml_declaration=True, encoding="UTF-8", pretty_print=True
    )
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for n, data in items.items():
            z.writestr(n, data)


def _write_fmi3_md(fmu, md, mvs, feedthrough, items):
    from lxml import etree

    root = etree.Element(
        "fmiModelDescription",
        fmiVersion="3.0",
        modelName=md.modelName,
        instantiationToken=md.instantiationToken,
        description=md.description or "",
        generationTool=md.generationTool or "",
        variableNamingConvention="flat",
    )
    etree.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=md.coSimulation.modelIdentifier,
        canHandleVariableCommunicationStepSize="true",
        fixedInternalStepSize=repr(float(md.coSimulation.fixedInternalStepSize)),
    )
    _add_units_and_experiment(root, md, mvs)
    mvx = etree.SubElement(root, "ModelVariables")
    vr = {}
    for i, m in enumerate(mvs):
        e = etree.SubElement(
            mvx,
            "Boolean" if m.type == "Boolean" else "Float64",
            name=m.name,
            valueReference=str(i),
            causality=m.causality,
            variability=m.variability,
        )
        if m.description:
            e.set("description", m.description)
        if m.unit:
            e.set("unit", m.unit)
        if m.start is not None and m.causality in ("input", "parameter"):
            e.set("start", str(m.start))
        vr[m.name] = i
    ms = etree.SubElement(root, "ModelStructure")
    outs = [m for m in mvs if m.causality == "output"]
    for m in outs:
        deps = " ".join(str(vr[d]) for d in feedthrough.get(m.name, ()) if d in vr)
        etree.SubElement(ms, "Output", valueReference=str(vr[m.name]), dependencies=deps)
    for m in outs:
        etree.SubElement(ms, "InitialUnknown", valueReference=str(vr[m.name]))
    _rezip(fmu, items, root)


def container_system(fmu_path, scenario=None):
    """A one-FMU master system for a container FMU (its variables already carry the
    scenario's names: ``LoadBench.x`` -> ``Container.LoadBench.x``)."""
    from fmpy import read_model_description

    from ..master.system import SystemDescription

    md = read_model_description(str(fmu_path), validate=False)
    nm = {v.name: f"Container.{v.name}" for v in md.modelVariables if "." in v.name}
    return SystemDescription(
        {"Container": Path(fmu_path)},
        [],
        name=f"container:{Path(fmu_path).stem}",
        name_map=nm,
        monolithic=True,
    )
