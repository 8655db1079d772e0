"""wheelrail's master and FMI 3.0 (issue 23, "The master"): `wheelrail run SCENARIO --fmus
standalone --fmi 3`, the scenario key `fmi`, the FMI 3.0 subsystem behind the Subsystem
interface (names onto array elements), and FMUs of the wrong FMI version or array size refused
naming both sides.

The end-to-end runs of the standalone FMI 3.0 pair need the builder's FMI 3.0 export
(fmu_src.standalone_build, ``fmi_version``); without it they skip.  Tolerance: FMI 3.0 and 2.0
are the same C runtime and data behind another FMI layer, so within 1e-12 relative (issue 23).
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from fmi3_vehicle_support import compile_wheel_chains, vehicle_map, wheel_chains_fmu
from fmu_src.standalone_build import build_standalone_fmus
from vehicle_fmu_support import C_VEHICLE_MAP, chain_vehicle_fmu, compile_chain_vehicle
from wheelrail.cli import main
from wheelrail.errors import FMUError, InterfaceError, ScenarioError
from wheelrail.host.fmpy3_subsystem import FMU3Subsystem
from wheelrail.host.interface import check_fmi_version, check_track_interface
from wheelrail.host.subsystems import open_subsystem
from wheelrail.io.scenario_files import builtin, replaced
from wheelrail.run import run_scenario

P0 = 98100.0


@pytest.fixture(scope="module")
def fmu3(tmp_path_factory):
    folder = tmp_path_factory.mktemp("wheel_chains3")
    return wheel_chains_fmu(compile_wheel_chains(folder, 2), folder / "Their3.fmu", 2)


# -- the FMI 3.0 subsystem --------------------------------------------------------------------
def test_open_subsystem_picks_the_fmi3_class_and_maps_names_onto_elements(fmu3) -> None:
    sub = open_subsystem(fmu3, ["rail_height[2]", "rail_height[1]"], {"m_body": 6875.0}, "Vehicle", 0.01)
    try:
        assert isinstance(sub, FMU3Subsystem)
        sub.set_inputs([2e-6, 1e-6])  # in the order of the names: element 2, then 1
        assert sub.get_outputs(["rail_height[1]", "rail_height[2]"]) == [1e-6, 2e-6]
        sub.start()
        state = sub.get_state()
        sub.do_step(0.0, 1e-4)
        after = sub.get_outputs(["wheel_height[1]", "body_height[2]"])
        sub.set_state(state)
        sub.do_step(0.0, 1e-4)  # restored and redone: the same step
        assert sub.get_outputs(["wheel_height[1]", "body_height[2]"]) == after
        sub.free_state(state)
        with pytest.raises(FMUError, match=r"Vehicle: the inputs must be 2 numbers"):
            sub.set_inputs([0.0])
        with pytest.raises(FMUError, match=r"Vehicle: doStep\(0.0001, -1.0\) failed: fmi3DoStep: the step size"):
            sub.do_step(1e-4, -1.0)
    finally:
        sub.terminate()


def test_fmi3_discard_is_a_refused_step(fmu3) -> None:
    """A step whose state would overflow: fmi3Discard, StepRefused with the FMU's message, the
    FMU still at the step's start (a smaller input then steps)."""
    from wheelrail.errors import StepRefused

    sub = open_subsystem(fmu3, ["rail_height[1]", "rail_height[2]"], {}, "Vehicle")
    try:
        sub.set_inputs([0.0, 0.0])
        sub.start()
        before = sub.get_outputs(["wheel_height[1]"])
        sub.set_inputs([1e200, 0.0])
        with pytest.raises(StepRefused, match=r"Vehicle: doStep\(0.0, 0.0001\) refused: fmi3DoStep: the state would "
                                              r"not be finite"):
            sub.do_step(0.0, 1e-4)
        assert sub.get_outputs(["wheel_height[1]"]) == before
        sub.set_inputs([0.0, 0.0])
        sub.do_step(0.0, 1e-4)
    finally:
        sub.terminate()


def test_a_start_value_of_an_array_element(fmu3) -> None:
    """`a[2]` sets element 2 of the array parameter `a`, the others kept; `a` as offsets."""
    from fmpy import read_model_description

    from wheelrail.host.interface import vehicle_offsets

    assert vehicle_offsets(read_model_description(str(fmu3))) == (0.0, 2.5)
    sub = open_subsystem(fmu3, ["rail_height[1]", "rail_height[2]"], {"a[2]": 3.0}, "Vehicle")
    try:
        assert sub.get_outputs(["a[1]", "a[2]"]) == [0.0, 3.0]
    finally:
        sub.terminate()
    with pytest.raises(FMUError, match=r"Vehicle: the FMU has no parameter `a\[3\]`"):
        open_subsystem(fmu3, ["rail_height[1]", "rail_height[2]"], {"a[3]": 3.0}, "Vehicle")


def test_an_array_input_is_set_whole(fmu3) -> None:
    with pytest.raises(FMUError, match=r"an array input is set whole: the array `rail_height` has 2 element\(s\), "
                                       r"the coupling names 1 of them"):
        open_subsystem(fmu3, ["rail_height[1]"], {}, "Vehicle")
    with pytest.raises(FMUError, match=r"`rail_height` is an array of 2 elements"):
        open_subsystem(fmu3, ["rail_height"], {}, "Vehicle")


# -- refused FMUs: naming both sides ------------------------------------------------------------
def test_the_wrong_fmi_version_is_refused_naming_both(fmu3, tmp_path) -> None:
    from fmpy import read_model_description

    with pytest.raises(InterfaceError, match=r"Their3.fmu is an FMI 3.0 FMU, the run needs an FMI 2.0 FMU"):
        check_fmi_version(read_model_description(str(fmu3)), fmu3, "2.0")
    fmi2 = chain_vehicle_fmu(compile_chain_vehicle(tmp_path), tmp_path / "Their2.fmu")
    with pytest.raises(InterfaceError, match=r"Their2.fmu is an FMI 2.0 FMU, the run needs an FMI 3.0 FMU \(--fmi 3\)"):
        check_fmi_version(read_model_description(str(fmi2)), fmi2, "3.0")


def test_fmi2_standalone_fmus_are_refused_for_an_fmi3_run(tmp_path) -> None:
    s = builtin("paper-fig8c").replace(fmus="standalone", tend=0.0008)
    build_standalone_fmus(s, tmp_path)
    with pytest.raises(InterfaceError, match=r"Track.fmu does not fit the scenario: it is an FMI 2.0 FMU built for a "
                                             r"track with 1 contact\(s\), the run needs an FMI 3.0 FMU"):
        run_scenario(s.replace(fmi="3"), backend="fmu", fmu_dir=tmp_path)


def _md(variables, fmi="3.0"):
    return SimpleNamespace(modelName="Track", fmiVersion=fmi, modelVariables=variables, coSimulation=None)


def _array(name, causality, unit, size):
    return SimpleNamespace(name=name, causality=causality, type="Float64", unit=unit, dimensions=[object()],
                           shape=(size,))


def test_an_array_of_the_wrong_size_is_refused_naming_both() -> None:
    """An FMI 3.0 Track whose per-contact arrays have 3 elements, for a scenario of 2 contacts."""
    md = _md([_array("P", "input", "N", 3), *(_array(n, "output", "m", 3) for n in ("w0", "z", "u_rail"))])
    with pytest.raises(InterfaceError, match=r"track FMU 'Track': `P` is an array of 3 element\(s\), the scenario "
                                             r"needs 2"):
        check_track_interface(md, n_contacts=2)
    check_track_interface(md, n_contacts=3)  # the right size fits


# -- the CLI ------------------------------------------------------------------------------------
def test_fmi3_with_the_python_fmus_is_one_line_exit_2(capsys, tmp_path) -> None:
    code = main(["run", "paper-fig8c", "--fmus", "python", "--fmi", "3", "--out", str(tmp_path / "o"), "--no-plot"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "--fmi 3 needs --fmus standalone (the Python FMUs are FMI 2.0)" in err
    with pytest.raises(ScenarioError, match=r'`fmi` = "3" needs fmus = "standalone"'):
        builtin("paper-fig8c").replace(fmi="3", fmus="python")
    assert builtin("paper-fig8c").replace(fmi="3").run.fmus.value == "auto"  # the default: standalone


# -- mixing FMI versions: another tool's vehicle with the standalone Track.fmu -------------------
def test_fmi3_vehicle_with_the_standalone_fmi2_track(fmu3) -> None:
    """The FMI 3.0 C vehicle (two wheels) with the standalone FMI 2.0 Track.fmu (built for the
    run): the run of the Python Track.fmu, to the C sums' round-off (issue 20: 1e-9)."""
    s = replaced(builtin("two-wheel-fig8c"), vehicle_fmu=str(fmu3), vehicle_fmu_map=vehicle_map(2), vehicle_fmu_P0=P0,
                 vehicle_file="", x_obs=[], tend=0.02)
    python = run_scenario(s, backend="fmu").result
    standalone = run_scenario(s.replace(fmus="standalone"), backend="fmu").result
    np.testing.assert_allclose(standalone.P, python.P, rtol=0, atol=1e-9 * P0)
    np.testing.assert_allclose(standalone.w0, python.w0, rtol=0, atol=1e-9 * np.max(np.abs(python.w0)))


def test_fmi2_vehicle_with_the_standalone_fmi3_track(tmp_path) -> None:
    fmi2 = chain_vehicle_fmu(compile_chain_vehicle(tmp_path), tmp_path / "Their2.fmu")
    s = replaced(builtin("paper-fig8c"), vehicle_fmu=str(fmi2), vehicle_fmu_map=C_VEHICLE_MAP, vehicle_fmu_P0=P0,
                 tend=0.05)
    two = run_scenario(s.replace(fmus="standalone"), backend="fmu").result
    three = run_scenario(s.replace(fmus="standalone", fmi="3"), backend="fmu").result
    np.testing.assert_allclose(three.P, two.P, rtol=1e-12, atol=0)
    np.testing.assert_allclose(three.w0, two.w0, rtol=1e-12, atol=0)


# -- the standalone FMI 3.0 pair ----------------------------------------------------------------
def test_the_standalone_fmi3_pair_equals_the_fmi2_pair() -> None:
    """The scenario key `fmi` builds and runs the FMI 3.0 pair (every built-in, both couplings,
    on pairs built beforehand: tests/test_standalone_equal.py::test_fmi3_pair_equals_the_fmi2_pair)."""
    s = builtin("bogie-fig8c-dynamic").replace(fmus="standalone", coupling="iterate", tend=0.02, x_obs=[])
    two = run_scenario(s).result
    three = run_scenario(s.replace(fmi="3")).result
    for field in ("P", "w0"):
        np.testing.assert_allclose(getattr(three, field), getattr(two, field), rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(getattr(two, field))), err_msg=field)


def test_wheelrail_run_fmus_standalone_fmi3(tmp_path) -> None:
    code = main(["run", "paper-fig8c", "--fmus", "standalone", "--fmi", "3", "--tend", "0.01",
                 "--out", str(tmp_path / "o"), "--no-plot"])
    assert code == 0
    assert (tmp_path / "o" / "summary.json").is_file()
