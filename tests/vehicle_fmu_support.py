"""Vehicle FMUs that are not wheelrail's, for tests/test_vehicle_fmu*.py.

* :func:`compile_chain_vehicle` compiles tests/c_vehicle/chain_vehicle.c (plain C, FMI 2.0) with
  the system C compiler into a shared library; :func:`chain_vehicle_fmu` zips it with a
  modelDescription.xml written here, optionally altered to make FMUs that do not fit (another
  unit, no feedthrough declared, no state save).
* :data:`C_VEHICLE_MAP` is the scenario map that reads it: names and signs differ from
  wheelrail's (heights upward positive, force on the rail upward positive, in kN).

Nothing here imports wheelrail: these FMUs come from "another tool".
"""
from __future__ import annotations

import shutil
import subprocess
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

C_SOURCE = Path(__file__).parent / "c_vehicle" / "chain_vehicle.c"
MODEL_IDENTIFIER = "chain_vehicle"
GUID = "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"  # the default compiled into chain_vehicle.c

#: The map of the C vehicle FMU (scenario key vehicle_fmu_map).
C_VEHICLE_MAP = {
    "P": {"name": "F_rail", "sign": -1},  # force on the rail, up positive [kN] -> compression [N]
    "u_rail": {"name": "z_rail", "sign": -1},  # rail surface height, up positive [m]
    "outputs": [{"name": n, "sign": -1} for n in ("z_wheel", "z_bogie", "z_body")],
}

_PARAMETERS = (  # (name, value reference, unit, start, description)
    ("m_wheel", 0, "kg", 1125.0, "Wheel (unsprung) mass"),
    ("m_bogie", 1, "kg", 2000.0, "Bogie mass"),
    ("m_body", 2, "kg", 6875.0, "Car body mass"),
    ("k_primary", 3, "N/m", 6.3e6, "Primary spring, wheel-bogie"),
    ("k_secondary", 4, "N/m", 390e3, "Secondary spring, bogie-body"),
    ("c_primary", 5, "N.s/m", 23e3, "Primary dashpot"),
    ("c_secondary", 6, "N.s/m", 20e3, "Secondary dashpot"),
    ("C_H", 7, "N/m1.5", 98.92e9, "Hertz constant"),
    ("g", 8, "m/s2", 9.81, "Gravitational acceleration; the whole weight acts at the wheel"),
)
_UNITS = {  # name -> BaseUnit attributes (None: no base unit)
    "kg": 'kg="1"', "N/m": 'kg="1" s="-2"', "N.s/m": 'kg="1" s="-1"', "N/m1.5": None, "m/s2": 'm="1" s="-2"',
    "m": 'm="1"', "kN": 'kg="1" m="1" s="-2" factor="1000"', "N": 'kg="1" m="1" s="-2"', "s": 's="1"',
    "mm": 'm="1" factor="0.001"',
}


def unit_definitions(units) -> str:  # noqa: ANN001
    """The <Unit> elements of ``units`` (names in :data:`_UNITS`) for a modelDescription's
    UnitDefinitions, the same in FMI 2.0 and 3.0."""
    return "\n".join(f'  <Unit name="{u}"><BaseUnit {_UNITS[u]}/></Unit>' if _UNITS.get(u) else
                     f'  <Unit name="{u}"/>' for u in units)


@dataclass(frozen=True)
class Variant:
    """What the modelDescription declares: the force unit, the rail input's unit, whether
    F_rail depends directly on z_rail, whether the state can be saved, whether it takes the
    input's derivative (canInterpolateInputs: a build with ``honour_derivatives``)."""

    force_unit: str = "kN"
    rail_unit: str = "m"
    feedthrough: bool = True
    state: bool = True
    interpolate: bool = False


def compile_chain_vehicle(folder: Path, rail_in_mm: bool = False, feedthrough: bool = True,
                          honour_derivatives: bool = False) -> Path:
    """The C vehicle as a shared library in ``folder`` (skips the test without a C compiler);
    ``rail_in_mm``: a build that takes z_rail in mm; not ``feedthrough``: a build whose force
    between steps is that of the input held over the last step; ``honour_derivatives``: a build
    whose contact force follows the linear input z_rail + (t' - t) dz_rail/dt inside the step
    (fmi2SetRealInputDerivatives)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (cc or gcc)")
    lib = folder / f"{MODEL_IDENTIFIER}.so"
    defines = (["-DRAIL_SCALE=1e-3"] * rail_in_mm + ["-DNO_FEEDTHROUGH"] * (not feedthrough)
               + ["-DHONOUR_DERIVATIVES"] * honour_derivatives)
    subprocess.run([cc, "-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared", *defines, "-o",
                    str(lib), str(C_SOURCE), "-lm"], check=True, capture_output=True, text=True)
    return lib


def model_description(variant: Variant = Variant()) -> str:
    """The C vehicle's modelDescription.xml for ``variant``."""
    rows = [f'  <ScalarVariable name="{n}" valueReference="{vr}" causality="parameter" variability="fixed" '
            f'description="{d}"><Real unit="{u}" start="{s!r}"/></ScalarVariable>' for n, vr, u, s, d in _PARAMETERS]
    rows.append('  <ScalarVariable name="start_static" valueReference="20" causality="parameter" variability="fixed" '
                'description="0: from rest (heights 0); 1: static equilibrium on the rail"><Integer start="0"/>'
                '</ScalarVariable>')
    over_step = "linear over a step, with its derivative" if variant.interpolate else "held over a step"
    rows.append(f'  <ScalarVariable name="z_rail" valueReference="10" causality="input" variability="continuous" '
                f'description="Height of the rail surface under the wheel, up positive; {over_step}">'
                f'<Real unit="{variant.rail_unit}" start="0.0"/></ScalarVariable>')
    rows.append(f'  <ScalarVariable name="F_rail" valueReference="11" causality="output" variability="continuous" '
                f'description="Force of the wheel on the rail, up positive (compression gives F_rail &lt; 0)">'
                f'<Real unit="{variant.force_unit}"/></ScalarVariable>')
    for i, (name, what) in enumerate((("z_wheel", "wheel"), ("z_bogie", "bogie"), ("z_body", "car body"))):
        rows.append(f'  <ScalarVariable name="{name}" valueReference="{12 + i}" causality="output" '
                    f'variability="continuous" description="Height of the {what}, up positive">'
                    f'<Real unit="m"/></ScalarVariable>')
    z_rail, F_rail = len(_PARAMETERS) + 2, len(_PARAMETERS) + 3  # 1-based indices
    deps = f'dependencies="{z_rail}"' if variant.feedthrough else 'dependencies=""'
    outputs = [f'<Unknown index="{F_rail}" {deps}/>'] + [f'<Unknown index="{F_rail + i}" dependencies=""/>'
                                                         for i in (1, 2, 3)]
    initial = [f'<Unknown index="{F_rail + i}"/>' for i in range(4)]
    units = sorted({u for _, _, u, _, _ in _PARAMETERS} | {variant.force_unit, variant.rail_unit, "m"})
    unit_xml = unit_definitions(units)
    state = "true" if variant.state else "false"
    interpolate = "true" if variant.interpolate else "false"
    about = ("Three-mass chain on a Hertz contact; heights up positive; input held over a step, contact force from "
             "the state at the step start and that input") if not variant.interpolate else (
        "Three-mass chain on a Hertz contact; heights up positive; input linear over a step (its derivative set by "
        "fmi2SetRealInputDerivatives), contact force at every RK4 stage")
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="chain_vehicle" guid="{GUID}" generationTool="hand-written C"
  description="{about}" variableNamingConvention="flat" numberOfEventIndicators="0">
<CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true"
  canGetAndSetFMUstate="{state}" canSerializeFMUstate="{state}" canInterpolateInputs="{interpolate}"/>
<UnitDefinitions>
{unit_xml}
</UnitDefinitions>
<DefaultExperiment startTime="0.0" stopTime="0.6" stepSize="1e-4"/>
<ModelVariables>
{chr(10).join(rows)}
</ModelVariables>
<ModelStructure>
  <Outputs>{"".join(outputs)}</Outputs>
  <InitialUnknowns>{"".join(initial)}</InitialUnknowns>
</ModelStructure>
</fmiModelDescription>
"""


def chain_vehicle_fmu(library: Path, dest: Path, variant: Variant = Variant()) -> Path:
    """Zip ``library`` and the modelDescription of ``variant`` into the FMU ``dest``."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", model_description(variant))
        z.write(library, f"binaries/linux64/{MODEL_IDENTIFIER}.so")
    return dest


def unique_name() -> str:
    return uuid.uuid4().hex[:8]
