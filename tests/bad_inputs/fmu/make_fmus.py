"""Regenerate the corrupt FMU files of the bad-input corpus (committed; run by hand).

    python tests/bad_inputs/fmu/make_fmus.py

Every file is small and built from text here, not from a real FMU, so the corpus does
not change when the project's FMUs are rebuilt.
"""
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

# a valid FMI 2.0 CS modelDescription of a 'Controller' (the names the closed loop needs)
MD2 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Controller" guid="{00000000-0000-0000-0000-000000000007}"
  variableNamingConvention="flat" generationTool="tests/bad_inputs">
  <CoSimulation modelIdentifier="Controller" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true"/>
  <ModelVariables>
    <ScalarVariable name="x_ref" valueReference="0" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="x_meas" valueReference="1" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="u_cmd" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="Ts" valueReference="3" causality="parameter" variability="fixed" initial="exact"><Real start="0.001"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="3" dependencies="1 2"/></Outputs>
    <InitialUnknowns><Unknown index="3" dependencies="1 2"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""

MD1 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="Controller" modelIdentifier="Controller"
  guid="{00000000-0000-0000-0000-000000000001}" numberOfContinuousStates="0" numberOfEventIndicators="0">
  <ModelVariables>
    <ScalarVariable name="x_ref" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <Implementation><CoSimulation_StandAlone><Capabilities canHandleVariableCommunicationStepSize="true"/></CoSimulation_StandAlone></Implementation>
</fmiModelDescription>
"""


def _zip(name, members):
    with zipfile.ZipFile(HERE / name, "w", zipfile.ZIP_DEFLATED) as z:
        for arc, data in members.items():
            z.writestr(arc, data)


def main():
    (HERE / "not_a_zip.fmu").write_text("this is a text file, not an FMU (a zip archive)\n")
    _zip("no_model_description.fmu", {"binaries/linux64/Controller.so": b"\x7fELF",
                                       "documentation/readme.txt": "no modelDescription.xml here\n"})
    _zip("no_binary.fmu", {"modelDescription.xml": MD2,
                           "binaries/win64/Controller.dll": b"MZ not for this platform"})
    _zip("bad_binary.fmu", {"modelDescription.xml": MD2,
                            "binaries/linux64/Controller.so": b"not an ELF shared object\n"})
    _zip("fmi1.fmu", {"modelDescription.xml": MD1,
                      "binaries/linux64/Controller.so": b"\x7fELF"})
    _zip("bad_xml.fmu", {"modelDescription.xml": MD2[:400],
                         "binaries/linux64/Controller.so": b"\x7fELF"})
    data = (HERE / "no_binary.fmu").read_bytes()
    (HERE / "truncated.fmu").write_bytes(data[: len(data) // 2])


if __name__ == "__main__":
    main()
