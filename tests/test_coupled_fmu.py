"""WheelRail.fmu: track and vehicle coupled by wheelrail's master inside one FMU.

* fmpy's validate_fmu, the parameters (every scenario key, with units), no fmpy inside;
* libcosim (a host without a loop solver) runs it on paper-fig8c, the quasi-static Hertz
  case over the corrugation, and matches ``wheelrail run paper-fig8c`` (direct) to 1e-6;
* libcosim connects a second FMU's force signal to its input F_ext; the effect equals a
  direct run with the same external load on the car body;
* refusals (a host step that is not a whole multiple of `step`), state save/restore.
"""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from wheelrail.model.coupled_variables import FIXED_KEYS
from vehicle_model.load import ExtraLoad
from wheelrail.cosim.coupling.config import CouplingMode
from wheelrail.cosim.master import simulate
from wheelrail.model.assemble import run_plan
from wheelrail.run import run_scenario
from wheelrail.model.assemble import direct_subsystems
from wheelrail.model.scenario import FIELD_NAMES, Scenario
from wheelrail.io.scenario_files import builtin, replaced

from conftest import FMI2_ERROR, RESILIENT_WHEEL_TOML


NS = 1_000_000_000  # libcosim's time unit


# -- libcosim, minimal ----------------------------------------------------------------------
class Cosim:
    """A libcosim fixed-step execution, stepped one communication step at a time."""

    def __init__(self, step: float) -> None:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver

        log_output_level(CosimLogLevel.WARNING)
        self.step_size = step
        self.ex = CosimExecution.from_step_size(step_size=round(step * NS))
        self.observer = CosimObserver.create_last_value()
        self.ex.add_observer(self.observer)
        self._slaves: list = []  # keep the slave objects alive

    def add(self, fmu: Path, name: str) -> tuple[int, dict[str, int]]:
        from libcosimpy.CosimSlave import CosimLocalSlave

        slave = CosimLocalSlave(fmu_path=str(fmu), instance_name=name)
        assert slave.ptr(), f"libcosim cannot load {fmu}"
        self._slaves.append(slave)
        index = self.ex.add_local_slave(slave)
        assert index >= 0
        return index, {v.name.decode(): v.reference for v in self.ex.slave_variables(index)}

    def run(self, index: int, refs: dict[str, int], names: list[str], n_steps: int) -> dict[str, np.ndarray]:
        """Step n_steps times; the Real outputs ``names`` at every communication point after t = 0."""
        rows = []
        for _ in range(n_steps):
            assert self.ex.step()
            rows.append(self.observer.last_real_values(index, [refs[n] for n in names]))
        values = np.array(rows)
        assert np.isfinite(values).all()  # libcosim reports success even after NaNs
        return {name: values[:, i] for i, name in enumerate(names)}


def _direct_with_load(s: Scenario, force) -> "object":
    """wheelrail's master over the in-process subsystems with F(t) on the car body."""
    track, vehicle = direct_subsystems(s, ExtraLoad(s.body_dof(), force))
    return simulate(track, vehicle, run_plan(s))


# -- the FMU -------------------------------------------------------------------------------
def test_validate_fmu_reports_nothing(coupled_fmu):
    assert validate_fmu(str(coupled_fmu)) == []


def test_every_scenario_key_is_a_parameter_with_units(coupled_fmu):
    md = read_model_description(str(coupled_fmu))
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    s = builtin("paper-fig8c")
    for key in FIELD_NAMES:
        if key in FIXED_KEYS:
            continue
        value = s.get(key)
        names = [f"{key}[{i}]" for i in range(1, len(value) + 1)] if isinstance(value, tuple) else [key]
        for name in names:
            assert name in params, name
            var = params[name]
            start = {"String": var.start, "Boolean": var.start in ("true", "1", True)}.get(var.type)
            start = float(var.start) if start is None else start
            expected = value[int(name[name.index("[") + 1:-1]) - 1] if "[" in name else value
            assert start == expected, name
            if var.type == "Real" and isinstance(expected, float) and key not in ("rtol", "omega", "coupling_tol"):
                assert var.unit, name  # every physical parameter has a unit (these three are ratios)
    units = {v.name: v.unit for v in md.modelVariables}
    assert (units["E"], units["m[1]"], units["c_vehicle[1]"], units["step"], units["C_H"]) == (
        "Pa", "kg", "N.s/m", "s", "N/m1.5")
    outputs = {v.name: v for v in md.modelVariables if v.causality == "output"}
    assert {"P", "w0", "z", "u_rail", "w[1]", "w[2]", "w[3]"} <= set(outputs)
    for name in ("iterations_last", "iterations_total", "steps", "unconverged_steps"):
        assert outputs[name].type == "Integer"
    f_ext = next(v for v in md.modelVariables if v.name == "F_ext")
    assert (f_ext.causality, f_ext.unit) == ("input", "N")
    # no direct feedthrough: F_ext acts through the steps only
    assert all(not u.dependencies for u in md.outputs)
    assert md.coSimulation.canGetAndSetFMUstate
    assert float(md.defaultExperiment.stepSize) == s.run.step and float(md.defaultExperiment.stopTime) == s.run.tend


def test_nothing_inside_imports_fmpy(coupled_fmu, tmp_path):
    with zipfile.ZipFile(coupled_fmu) as z:
        sources = {n: z.read(n).decode() for n in z.namelist() if n.endswith(".py")}
        z.extractall(tmp_path)
    assert any(n.startswith("resources/wheelrail/") for n in sources)
    offending = [n for n, text in sources.items() if re.search(r"^\s*(import|from) fmpy\b", text, re.M)]
    assert offending == []
    # the slave imports and runs with fmpy unimportable and only the FMU's own packages
    resources = tmp_path / "resources"
    code = textwrap.dedent(f"""
        import sys
        sys.modules["fmpy"] = None
        sys.path.insert(0, {str(resources)!r})
        import wheelrail_coupled_slave as m
        fmu = m.WheelRail(instance_name="x", resources={str(resources)!r})
        fmu.exit_initialization_mode()
        assert fmu.do_step(0.0, 8e-4), "step refused"
        import wheelrail
        assert wheelrail.__file__.startswith({str(resources)!r}), wheelrail.__file__
        print(fmu._output("steps"))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "10"


def test_libcosim_runs_paper_fig8c_as_wheelrail_run_does(coupled_fmu):
    s = builtin("paper-fig8c")
    assert s.coupling.mode == CouplingMode.LOOP_SOLVE.value and s.contact.law == "hertz"
    assert s.irregularity.kind == "corrugation"
    direct = run_scenario(s, backend="direct").result
    every = 5  # host step 4e-4 s = 5 internal steps of 8e-5 s
    cosim = Cosim(every * s.run.step)
    index, refs = cosim.add(coupled_fmu, "wheelrail")
    n = round(s.run.tend / cosim.step_size)
    got = cosim.run(index, refs, ["P", "w0", "z", "u_rail", "w[1]", "w[2]", "w[3]"], n)
    k = np.arange(1, n + 1) * every
    P_scale, w_scale = np.abs(direct.P).max(), np.abs(direct.w).max()
    assert np.max(np.abs(got["P"] - direct.P[0, k])) <= 1e-6 * P_scale
    for i in range(3):
        assert np.max(np.abs(got[f"w[{i + 1}]"] - direct.w[i, k])) <= 1e-6 * w_scale
    for name in ("w0", "z", "u_rail"):
        assert np.max(np.abs(got[name] - getattr(direct, name)[0, k])) <= 1e-6 * w_scale
    # the stiff Hertz loop over the corrugation: the contact is lost and regained
    assert direct.P.min() == 0.0 and direct.P.max() > 1.4 * s.P0
    stats = cosim.observer.last_integer_values(index, [refs["steps"], refs["iterations_total"]])
    assert stats == [round(s.run.tend / s.run.step), int(direct.iterations[1:].sum())]


def _source_fmu(folder: Path) -> Path:
    """A tiny pythonfmu FMU with output F = A sin(2 pi f t) [N]."""
    from pythonfmu import FmuBuilder

    script = folder / "wheelrail_test_force_source.py"
    script.write_text(textwrap.dedent('''
        import math
        from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

        class ForceSource(Fmi2Slave):
            description = "F = A sin(2 pi f t)"

            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.A, self.f, self.F = 20e3, 15.0, 0.0
                self.register_variable(Real("A", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
                self.register_variable(Real("f", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
                self.register_variable(Real("F", causality=Fmi2Causality.output,
                                            variability=Fmi2Variability.continuous))

            def do_step(self, t, h):
                self.F = self.A * math.sin(2 * math.pi * self.f * (t + h))
                return True
    '''))
    try:
        return Path(FmuBuilder.build_FMU(script, dest=folder / "ForceSource.fmu"))
    finally:
        sys.path[:] = [p for p in sys.path if p != str(folder)]
        sys.modules.pop(script.stem, None)


def test_libcosim_connects_a_force_source_to_F_ext(coupled_fmu, tmp_path):
    s = builtin("paper-fig8c").replace(tend=0.16)  # before the corrugation: the load's effect alone
    every, A, f = 10, 20e3, 15.0
    H = every * s.run.step
    cosim = Cosim(H)
    wr, wr_refs = cosim.add(coupled_fmu, "wheelrail")
    src, src_refs = cosim.add(_source_fmu(tmp_path), "source")
    assert cosim.ex.connect_real_variables(src, src_refs["F"], wr, wr_refs["F_ext"]) == 0  # C status: 0 = ok
    n = round(s.run.tend / H)
    got = cosim.run(wr, wr_refs, ["P", "w[1]", "w[3]", "F_ext"], n)

    def held(t: float) -> float:  # the source's value at the start of the host step ending at or after t
        k = max(math.ceil(t / H - 1e-9) - 1, 0)
        return A * math.sin(2 * math.pi * f * k * H)

    # what the wheelrail slave was given for each step: the source's output at the step's start
    np.testing.assert_allclose(got["F_ext"], [held(t) for t in np.arange(1, n + 1) * H], atol=1e-9)
    loaded, plain = _direct_with_load(s, held), run_scenario(s, backend="direct").result
    k = np.arange(1, n + 1) * every
    assert np.max(np.abs(got["P"] - loaded.P[0, k])) <= 1e-6 * np.abs(loaded.P).max()
    assert np.max(np.abs(got["w[3]"] - loaded.w[2, k])) <= 1e-6 * np.abs(loaded.w).max()
    # the effect is real: a 20 kN body force changes the contact force by kilonewtons
    assert np.max(np.abs(loaded.P - plain.P)) > 2e3


def _instance(open_fmu, path, values=None):
    inst = open_fmu(path, values=values)
    inst.init()
    return inst


def test_any_communication_step_is_taken_in_equal_substeps(coupled_fmu, open_fmu):
    """H = 1e-4 s against the internal step 8e-5 s (libcosim's default grid): each host step
    is two internal steps of 5e-5 s, so the FMU follows the direct run at step 5e-5 s --
    exactly, since the internal grid is then k * 5e-5 s, the direct run's own."""
    s = builtin("paper-fig8c").replace(tend=0.01, x_z1=0.0)  # corrugation from the start
    inst = _instance(open_fmu, coupled_fmu, {"x_z1": 0.0})
    H, n = 1e-4, 100
    vr = inst.vr(["steps"])
    got = []
    for k in range(n):
        inst.step(k * H, H)
        got.append(inst.get(["P", "w0"]))
    assert inst.fmu.getInteger(vr) == [2 * n]
    direct = run_scenario(s.replace(step=5e-5), backend="direct").result
    P, w0 = np.array(got).T
    np.testing.assert_array_equal(P, direct.P[0, 2::2])
    np.testing.assert_array_equal(w0, direct.w0[0, 2::2])


def test_a_whole_multiple_keeps_the_internal_step(coupled_fmu, open_fmu):
    """H = 2 h: exactly the steps of the direct run at the scenario's own step."""
    s = builtin("paper-fig8c").replace(tend=0.008, x_z1=0.0)
    inst = _instance(open_fmu, coupled_fmu, {"x_z1": 0.0})
    H = 2 * s.run.step
    got = []
    for k in range(50):
        inst.step(k * H, H)
        got.append(inst.get(["P"])[0])
    direct = run_scenario(s, backend="direct").result
    np.testing.assert_array_equal(got, direct.P[0, 2::2])


def test_static_start_under_a_constant_F_ext(coupled_fmu, open_fmu):
    s = builtin("paper-fig8c")
    inst = _instance(open_fmu, coupled_fmu, {"initial": "static", "irregularity": "none", "F_ext": 10e3})
    P0 = inst.get(["P"])[0]
    assert P0 == pytest.approx(s.P0 + 10e3, rel=1e-12)
    for k in range(20):
        inst.step(k * 8e-4, 8e-4)
    assert inst.get(["P"])[0] == pytest.approx(s.P0 + 10e3, rel=1e-9)  # static: nothing moves


def test_state_restore_reproduces_the_continuation(coupled_fmu, open_fmu):
    inst = _instance(open_fmu, coupled_fmu, {"x_z1": 0.0})  # corrugation from the start
    H, names = 8e-4, ["P", "w[1]", "w0"]
    for k in range(5):
        inst.step(k * H, H)
    state = inst.fmu.getFMUstate()
    first = []
    for k in range(5, 10):
        inst.step(k * H, H)
        first.append(inst.get(names))
    inst.fmu.setFMUstate(state)
    data = inst.fmu.serializeFMUstate(state)
    again = []
    for k in range(5, 10):
        inst.step(k * H, H)
        again.append(inst.get(names))
    assert again == first
    other = _instance(open_fmu, coupled_fmu, {"x_z1": 0.0})
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(data))
    other.step(5 * H, H)
    assert other.get(names) == first[0]
    inst.fmu.freeFMUstate(state)


def test_bad_parameter_is_an_error(coupled_fmu, open_fmu):
    inst = open_fmu(coupled_fmu, values={"m[1]": -1.0})
    with pytest.raises(FMICallException) as err:
        inst.init()  # fmi2Error from fmi2ExitInitializationMode, not fmi2Fatal
    assert err.value.status == FMI2_ERROR
    assert any("`m[1]`" in m for m in inst.errors())
    with pytest.raises(FMICallException) as err:
        inst.step(0.0, 8e-4)
    assert err.value.status == FMI2_ERROR


def test_cli_builds_the_coupled_fmu_with_a_vehicle_file(tmp_path, open_fmu):
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run(
        [sys.executable, "-m", "wheelrail.cli", "build", "--coupled", "paper-fig8c", "--vehicle",
         str(RESILIENT_WHEEL_TOML), "--out", str(tmp_path)],
        capture_output=True, text=True, cwd=root, timeout=120,
    )
    assert out.returncode == 0, out.stderr
    fmu = tmp_path / "WheelRail.fmu"
    assert validate_fmu(str(fmu)) == []
    names = {v.name for v in read_model_description(str(fmu)).modelVariables}
    assert "w[4]" in names and "m[1]" not in names and "C_H" in names
    with zipfile.ZipFile(fmu) as z:
        config = json.loads(z.read("resources/wheelrail_coupled_config.json"))
        assert config["vehicle_file"] in {Path(n).name for n in z.namelist()}
    # and it runs the file's vehicle like the direct backend
    inst = _instance(open_fmu, fmu)
    for k in range(10):
        inst.step(k * 8e-4, 8e-4)
    direct = run_scenario(replaced(builtin("paper-fig8c"), vehicle_file=str(RESILIENT_WHEEL_TOML), tend=0.008),
                          backend="direct").result
    got = inst.get(["P", "w[1]", "w[4]"])
    assert got == [direct.P[0, -1], direct.w[0, -1], direct.w[3, -1]]
