"""A standing fuzz test of the command line (issue 11, point 8): random scenario files,
valid and invalid keys, types and values, through ``wheelrail run``.  Whatever the input:
exit 0, 1 or 2; a failure is one line, never a traceback; summary.json is strict JSON (no
NaN or Infinity).

The runs are kept cheap: the direct backend, at most 25 steps, and a few speeds so that
the dynamic track's fits are reused.
"""
from __future__ import annotations

import json
import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wheelrail.cli import main
from wheelrail.model.scenario import FIELD_NAMES

JUNK = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8), st.lists(st.floats(-1e3, 1e3), max_size=4),
)
POSITIVE = st.one_of(st.floats(1e-3, 1e9), st.sampled_from([0.0, -1.0, math.nan, math.inf, 1e300]))
CHOICES = {
    "track_model": ["quasi-static", "dynamic", "exact"], "contact": ["permanent", "linear", "hertz", "glue"],
    "gravity": ["wheel", "each", "moon"], "initial": ["rest", "static", "moving"],
    "irregularity": ["none", "corrugation", "profile"], "coupling": ["iterate", "loop-solve", "explicit"],
    "ordering": ["gauss-seidel", "jacobi"], "update": ["fixed-point", "relaxation", "aitken", "iqn-ils"],
    "track_hold": ["linear", "end"], "on_nonconvergence": ["error", "warn"],
}
#: key -> values worth trying (plausible, boundary and wrong)
VALUES: dict[str, Any] = {
    "v": st.sampled_from([0.0, 50.0, 100.0, 621.0, 700.0, -5.0, math.nan]),
    "E": POSITIVE, "I": POSITIVE, "rho": POSITIVE, "K0": POSITIVE, "c": st.sampled_from([0.0, 1.56e3, -1.0]),
    "G_P": POSITIVE, "H_P": POSITIVE, "e": st.sampled_from([0.0, 3.5e-4, 2e-3, -1e-3, math.inf]),
    "x_z1": st.sampled_from([0.0, 0.1, 20.0, -1.0]), "x_z2": st.sampled_from([0.3, 40.0, -5.0]),
    "wavelength": st.sampled_from([1.0, 0.05, 0.0, -1.0]),
    "m": st.lists(st.sampled_from([1125.0, 2000.0, 0.0, -1.0]), min_size=0, max_size=4),
    "k": st.lists(st.sampled_from([6.3e6, 390e3, 0.0]), max_size=3),
    "c_vehicle": st.lists(st.sampled_from([23e3, 0.0, -1.0]), max_size=3),
    "C_H": POSITIVE, "k_c": POSITIVE, "g": st.sampled_from([9.81, 0.0, -9.81]),
    "step": st.sampled_from([2e-4, 4e-4, 1e-4, 0.0, -1e-4, 1e-300]),
    "tend": st.sampled_from([0.004, 0.002, 0.0, -1.0, 1e6]),
    "rtol": st.sampled_from([1e-10, 0.0, -1.0, 1e-300]), "atol_P": st.sampled_from([1e-6, 0.0, -1.0]),
    "atol_u": st.sampled_from([1e-16, 0.0]), "max_iterations": st.sampled_from([50, 1, 0, 2.5]),
    "omega": st.sampled_from([0.01, 1.0, 0.0, 2.0]), "reuse": st.sampled_from([4, 0, -1]),
    "extrapolation": st.sampled_from([0, 1, 2, 3]), "bracket": st.sampled_from([True, False, "yes"]),
    "profile_file": st.sampled_from(["", "missing.csv", "profile.csv"]),
    "vehicle_file": st.sampled_from(["", "resilient_wheel_vehicle.toml", "missing.toml"]),
    **{k: st.sampled_from(v) for k, v in CHOICES.items()},
}


@st.composite
def scenario_tables(draw) -> dict[str, Any]:
    keys = draw(st.lists(st.sampled_from(sorted(VALUES) + ["vv", "scenario", "name"]), max_size=6, unique=True))
    table: dict[str, Any] = {"tend": 0.004, "step": 2e-4}  # cheap unless the fuzz changes them
    for key in keys:
        if key == "scenario":
            table[key] = draw(st.sampled_from(["paper-fig8c", "paper-fig7a-dynamic", "no-such"]))
        elif key == "name":
            table[key] = draw(st.sampled_from(["../x", "", "/abs", "ok"]))
        else:
            table[key] = draw(VALUES.get(key, JUNK) if draw(st.booleans()) else JUNK)
    if table.get("tend") not in (None,) and isinstance(table.get("tend"), (int, float)) and table["tend"] > 0.01:
        table["tend"] = table["tend"] if table["tend"] > 100 else 0.004  # huge: refused before running
    return table


def _toml_value(value: Any) -> str | None:
    if value is None:
        return None  # TOML has no null: the key is left out
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        items = [_toml_value(v) for v in value]
        return "[" + ", ".join(i for i in items if i is not None) + "]"
    raise TypeError(value)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(table=scenario_tables())
def test_random_scenario_files_never_give_a_traceback(table: dict[str, Any], tmp_path_factory, capsys) -> None:
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "profile.csv").write_text("x, z\n0, 0\n1, -1e-4\n2, 0\n")
    lines = [f"{k} = {v}" for k, v in ((k, _toml_value(v)) for k, v in table.items()) if v is not None]
    (folder / "s.toml").write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    code = main(["run", str(folder / "s.toml"), "--backend", "direct", "--no-plot", "--out", str(folder / "out")])
    captured = capsys.readouterr()
    assert code in (0, 1, 2), (table, captured.err)
    assert "Traceback" not in captured.err
    if code:
        one_line = len(captured.err.strip().splitlines()) == 1
        assert one_line and captured.err.startswith("wheelrail: error:"), captured.err
        assert not (folder / "out" / "summary.json").exists()
    else:
        text = (folder / "out" / "summary.json").read_text()
        json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in summary.json of {table}"))
    assert set(k for k in table if k in FIELD_NAMES) <= set(FIELD_NAMES)
