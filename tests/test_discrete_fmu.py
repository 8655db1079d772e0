"""The discrete track through the FMUs (issue 22, point 2): the Python Track.fmu carries it with
the same inputs P / P[i] and outputs u_rail / u_rail[i] and equals the direct backend.  The
standalone C FMUs carry it too, FMI 2.0 and 3.0 (tests/test_standalone_discrete.py)."""
from __future__ import annotations

import numpy as np
import pytest

from wheelrail import builtin, run_scenario

RTOL = 1e-9


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("name", ["sleepers-wheel-v50-eb", "sleepers-two-wheel-v50"])
def test_python_fmus_equal_the_direct_backend(name):
    s = builtin(name).replace(tend=0.001, rail_beam="euler-bernoulli", bay_x0=0.17)  # EB: a 1 s ring set-up
    fmu, direct = run_scenario(s, backend="fmu").result, run_scenario(s, backend="direct").result
    assert fmu.P.shape == direct.P.shape == (s.n_contacts, 51)
    for field in ("P", "w0", "u_rail", "w"):
        assert _rel(getattr(fmu, field), getattr(direct, field)) <= RTOL, field


def test_the_track_fmu_parameters_give_the_scenario_back():
    from wheelrail.model.assemble import input_mode_for
    from wheelrail.model.fmu_parameters import track_keys, track_parameters
    from fmu_src.parameter_files import read_parameter_files
    from wheelrail.model.scenario import build

    s = builtin("sleepers-wheel-v50-midspan").replace(pad_k=1.5e8)
    keys = track_keys(track_parameters(s, input_mode_for(s)))
    assert keys["track_file"] == "ballasted-uic60.toml" and keys["bay_x0"] == 0.3
    data = {**s.to_dict(), **keys}  # as Track.fmu builds its scenario, reading its track file itself
    assert build(data, read_parameter_files(data)).track == s.track
