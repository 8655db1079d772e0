"""libcosim and FMI 3.0 (issue 23, "libcosim"): libcosim (libcosimpy 0.0.6) loads FMI 2.0 FMUs
only, and libcosimpy segfaults on the NULL slave it gets for an FMI 3.0 one.  wheelrail's libcosim
tools (tests/libcosim_support.py, through wheelrail.host.interface.check_fmi2_host) refuse an
FMI 3.0 FMU, or an SSP holding one, in one line before libcosimpy sees it."""
from __future__ import annotations

import zipfile

import pytest

from fmi3_vehicle_support import compile_wheel_chains, wheel_chains_fmu
from wheelrail.errors import InterfaceError

pytest.importorskip("libcosimpy")

import libcosim_support as lc  # noqa: E402  (after the skip: it needs libcosimpy)

MESSAGE = r"is an FMI 3.0 FMU; libcosim runs FMI 2.0 FMUs only: use the FMI 2.0 kind \(--fmi 2, the default\)$"


@pytest.fixture(scope="module")
def fmu3(tmp_path_factory):
    folder = tmp_path_factory.mktemp("wheel_chains3")
    return wheel_chains_fmu(compile_wheel_chains(folder), folder / "Their3.fmu")


def test_an_fmi3_fmu_is_refused_before_libcosimpy(fmu3) -> None:
    execution = lc.fixed_step_execution(1e-4)
    with pytest.raises(InterfaceError, match=r"^Their3.fmu " + MESSAGE) as info:
        lc.add_slave(execution, fmu3, "Vehicle")
    assert "\n" not in str(info.value)


def test_an_ssp_holding_an_fmi3_fmu_is_refused_before_libcosimpy(fmu3, tmp_path) -> None:
    ssp = tmp_path / "their.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", "<ssd:SystemStructureDescription/>")
        z.write(fmu3, "resources/Their3.fmu")
    with pytest.raises(InterfaceError, match=r"^their.ssp:resources/Their3.fmu " + MESSAGE):
        lc.ssp_execution(ssp)


def test_an_fmi2_fmu_still_loads(fmu_dir) -> None:
    execution = lc.fixed_step_execution(1e-4)
    assert lc.add_slave(execution, fmu_dir / "Vehicle.fmu", "Vehicle") == 0
