"""An FMI 3.0 vehicle FMU that is not wheelrail's, for tests/test_fmi3_*.py.

* :func:`compile_wheel_chains` compiles tests/c_vehicle3/wheel_chains3.c (plain C, FMI 3.0 from
  its own header) with the system C compiler, for ``n_wheels`` independent chains (with
  ``intermediate_update``: -DINTERMEDIATE_UPDATE, the rail heights asked for at each sub-step's
  midpoint through fmi3IntermediateUpdateCallback); :func:`wheel_chains_fmu` zips it with a
  modelDescription.xml written here (:class:`Variant` says what it declares).
* :func:`vehicle_map` is the scenario's ``[vehicle_fmu_map]`` that reads it: other names than
  wheelrail's, heights up positive, the force on the rail up positive and in kN, and every
  per-wheel variable an array (the rail heights in, the forces out).

Nothing here imports wheelrail: this FMU comes from "another tool".
"""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest
from vehicle_fmu_support import unit_definitions

C_DIR = Path(__file__).parent / "c_vehicle3"
MODEL_IDENTIFIER = "wheel_chains3"
TOKEN = "{5d0c7a3e-2b61-4f0e-9a57-3c1e0f3a0b71}"  # the default compiled into wheel_chains3.c

_PARAMETERS = (  # (name, value reference, unit, start, description)
    ("m_wheel", 1, "kg", 1125.0, "Wheel (unsprung) mass of each chain"),
    ("m_bogie", 2, "kg", 2000.0, "Bogie mass of each chain"),
    ("m_body", 3, "kg", 6875.0, "Car body mass of each chain"),
    ("k_primary", 4, "N/m", 6.3e6, "Primary spring, wheel-bogie"),
    ("k_secondary", 5, "N/m", 390e3, "Secondary spring, bogie-body"),
    ("c_primary", 6, "N.s/m", 23e3, "Primary dashpot"),
    ("c_secondary", 7, "N.s/m", 20e3, "Secondary dashpot"),
    ("C_H", 8, "N/m1.5", 98.92e9, "Hertz constant"),
    ("g", 9, "m/s2", 9.81, "Gravitational acceleration; each chain's whole weight acts at its wheel"),
)
HEIGHTS = ("wheel_height", "bogie_height", "body_height")


@dataclass(frozen=True)
class Variant:
    """What the modelDescription declares: the force unit, whether wheel_force depends directly
    on rail_height, whether the state can be saved, and whether it provides intermediate update
    of rail_height (and the two counters of a -DINTERMEDIATE_UPDATE build): only for that build;
    ``scalars`` (one wheel only): the per-wheel variables declared as scalars, not arrays of one."""

    force_unit: str = "kN"
    feedthrough: bool = True
    state: bool = True
    intermediate_update: bool = False
    scalars: bool = False


def vehicle_map(n_wheels: int = 1, positions: tuple[float, ...] = (0.0, 2.5), elements: bool = False) -> dict:
    """The map of the FMU: P and u_rail the arrays wheel_force and rail_height (``elements``:
    element by element, "P[i]" = "wheel_force[i]"), the heights of the first chain recorded."""
    P, u = {"name": "wheel_force", "sign": -1}, {"name": "rail_height", "sign": -1}
    vmap: dict = {"outputs": [{"name": f"{n}[1]", "sign": -1} for n in HEIGHTS]}
    if elements:
        for i in range(1, n_wheels + 1):
            vmap[f"P[{i}]"] = {**P, "name": f"wheel_force[{i}]"}
            vmap[f"u_rail[{i}]"] = {**u, "name": f"rail_height[{i}]"}
    else:
        vmap.update(P=P, u_rail=u)
    if n_wheels > 1:
        vmap["positions"] = list(positions[:n_wheels])
    return vmap


def compile_wheel_chains(folder: Path, n_wheels: int = 1, intermediate_update: bool = False) -> Path:
    """The C vehicle of ``n_wheels`` chains as a shared library in ``folder`` (skips the test
    without a C compiler); ``intermediate_update``: built with -DINTERMEDIATE_UPDATE."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (cc or gcc)")
    lib = folder / f"{MODEL_IDENTIFIER}.so"
    options = ["-DINTERMEDIATE_UPDATE"] if intermediate_update else []
    subprocess.run([cc, "-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared",
                    f"-DN_WHEELS={n_wheels}", *options, "-I", str(C_DIR), "-o", str(lib),
                    str(C_DIR / "wheel_chains3.c"), "-lm"],
                   check=True, capture_output=True, text=True)
    return lib


def model_description(n_wheels: int, variant: Variant = Variant()) -> str:
    """The C vehicle's modelDescription.xml (FMI 3.0) for ``n_wheels`` chains and ``variant``."""
    if variant.scalars and n_wheels != 1:
        raise ValueError("scalars: one wheel only")
    dim = "" if variant.scalars else '<Dimension valueReference="10"/>'
    rows = ['  <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>']
    rows += [f'  <Float64 name="{n}" valueReference="{vr}" causality="parameter" variability="fixed" unit="{u}" '
             f'start="{s!r}" description="{d}"/>' for n, vr, u, s, d in _PARAMETERS]
    rows.append(f'  <UInt64 name="n_wheels" valueReference="10" causality="structuralParameter" variability="fixed" '
                f'start="{n_wheels}" description="Number of chains (wheels), fixed by the build"/>')
    rows.append('  <Boolean name="start_static" valueReference="11" causality="parameter" variability="fixed" '
                'start="false" description="false: from rest (heights 0); true: static equilibrium on the rail"/>')
    offsets = " ".join(repr(2.5 * w) for w in range(n_wheels))
    rows.append(f'  <Float64 name="a" valueReference="12" causality="parameter" variability="fixed" unit="m" '
                f'start="{offsets}" description="How far each wheel trails the first (2.5 m apart)">{dim}</Float64>')
    zeros = " ".join(["0.0"] * n_wheels)
    if variant.intermediate_update:
        counters = (("requests", 13, "intermediate updates requested a set of rail_height"),
                    ("sets", 14, "fmi3SetFloat64 calls answered a request"))
        rows += [f'  <Float64 name="intermediate_{what}" valueReference="{vr}" causality="local" '
                 f'variability="discrete" description="How many {about} (over the instance\'s life)"/>'
                 for what, vr, about in counters]
        how, update = "asked for at each sub-step's midpoint in intermediate updates (held without them)", \
            ' intermediateUpdate="true"'
    else:
        how, update = "held over a step", ""
    rows.append(f'  <Float64 name="rail_height" valueReference="20" causality="input" variability="continuous" '
                f'unit="m" start="{zeros}" description="Height of the rail surface under each wheel, up positive; '
                f'{how}"{update}>{dim}</Float64>')
    rows.append(f'  <Float64 name="wheel_force" valueReference="21" causality="output" variability="continuous" '
                f'unit="{variant.force_unit}" description="Force of each wheel on the rail, up positive '
                f'(compression gives wheel_force &lt; 0)">{dim}</Float64>')
    for vr, name in enumerate(HEIGHTS, start=22):
        rows.append(f'  <Float64 name="{name}" valueReference="{vr}" causality="output" variability="continuous" '
                    f'unit="m" description="Height of each chain\'s {name.split("_")[0]}, up positive">{dim}</Float64>')
    deps = 'dependencies="20" dependenciesKind="dependent"' if variant.feedthrough else 'dependencies=""'
    structure = [f'<Output valueReference="21" {deps}/>'] + [f'<Output valueReference="{vr}" dependencies=""/>'
                                                             for vr in (22, 23, 24)]
    structure += [f'<InitialUnknown valueReference="{vr}" dependencies=""/>' for vr in (21, 22, 23, 24)]
    units = sorted({u for _, _, u, _, _ in _PARAMETERS} | {variant.force_unit, "m", "s"})
    unit_xml = unit_definitions(units)
    state = "true" if variant.state else "false"
    if variant.intermediate_update:
        about = (f"{n_wheels} independent three-mass chains on Hertz contacts; heights up positive; the rail heights "
                 "at each sub-step's midpoint from fmi3IntermediateUpdateCallback (held without one), the contact "
                 "forces at every RK4 stage")
        iu = 'providesIntermediateUpdate="true" recommendedIntermediateInputSmoothness="0"'
    else:
        about = (f"{n_wheels} independent three-mass chains on Hertz contacts; heights up positive; inputs held over a "
                 "step, contact forces from the state at the step start and those inputs")
        iu = 'providesIntermediateUpdate="false"'

    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="wheel_chains3" instantiationToken="{TOKEN}"
  generationTool="hand-written C" description="{about}" variableNamingConvention="structured">
<CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true"
  canGetAndSetFMUState="{state}" canSerializeFMUState="{state}" {iu}
  canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false"/>
<UnitDefinitions>
{unit_xml}
</UnitDefinitions>
<DefaultExperiment startTime="0.0" stopTime="0.6" stepSize="1e-4"/>
<ModelVariables>
{chr(10).join(rows)}
</ModelVariables>
<ModelStructure>
  {chr(10).join("  " + s for s in structure).strip()}
</ModelStructure>
</fmiModelDescription>
"""


def wheel_chains_fmu(library: Path, dest: Path, n_wheels: int = 1, variant: Variant = Variant()) -> Path:
    """Zip ``library`` (built for ``n_wheels``) and its modelDescription into the FMU ``dest``."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", model_description(n_wheels, variant))
        z.write(library, f"binaries/x86_64-linux/{MODEL_IDENTIFIER}.so")
    return dest
