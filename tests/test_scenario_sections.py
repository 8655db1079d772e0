"""The scenario's sections: the one table of flat key -> section, the flat dicts, and the files
read once, before the sections are built (no section opens a file)."""
from __future__ import annotations

from pathlib import Path

import pytest

import wheelrail
from conftest import RESILIENT_WHEEL_TOML
from wheelrail.errors import ScenarioError
from wheelrail.model import files, scenario
from wheelrail.model.scenario import FIELD_NAMES, FIELD_TYPES, KEYS, Scenario, build
from wheelrail.model.scenario_sections import IrregularitySection, VehicleSection
from wheelrail.model.vehicle_file import load_vehicle_toml
from wheelrail.model.vehicle_fmu import VEHICLE_FMU_KEYS


def test_every_flat_key_lives_in_one_section_field_and_comes_back_flat() -> None:
    s = wheelrail.builtin("bogie-fig8c")
    assert FIELD_NAMES == ("name", "description", *KEYS) and set(FIELD_TYPES) == set(FIELD_NAMES)
    assert len(set(KEYS.values())) == len(KEYS)  # no two keys share a field
    flat = s.to_dict()
    assert list(flat) == [k for k in FIELD_NAMES if k not in VEHICLE_FMU_KEYS]  # the order of the flat dicts
    for key, (section, name) in KEYS.items():
        assert s.get(key) is getattr(getattr(s, section), name)
    assert build(flat) == s and s.replace(v=80.0).track.v == 80.0 == s.replace(v=80.0).get("v")
    assert (s.get("c_vehicle"), s.get("contact"), s.get("coupling"), s.get("irregularity")) == (
        s.vehicle.c, s.contact.law, s.coupling.mode, s.irregularity.kind)


def test_a_bad_value_names_the_key_the_user_wrote_not_the_field() -> None:
    with pytest.raises(ScenarioError, match=r"^scenario key `c_vehicle\[1\]` must be finite and >= 0") as err:
        build({"c_vehicle": [-23e3, 20e3]})
    assert err.value.key == "c_vehicle"
    with pytest.raises(ScenarioError, match=r"^scenario key `irregularity` must be one of") as err:
        build({"irregularity": "bumps"})
    assert err.value.key == "irregularity"


def _no_file_access(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args, **kwargs):  # noqa: ANN002, ANN003
        raise AssertionError("a file was opened")

    monkeypatch.setattr(files, "read_text", refuse)
    monkeypatch.setattr(scenario, "read_inputs", refuse)
    monkeypatch.setattr(Path, "read_bytes", refuse)
    monkeypatch.setattr(Path, "read_text", refuse)


def test_sections_hold_what_was_read_and_open_no_file(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    spec = load_vehicle_toml(RESILIENT_WHEEL_TOML)
    profile = tmp_path / "p.csv"
    profile.write_text("x,z\n0,0\n1,1e-4\n2,0\n")
    loaded = build({"vehicle_file": str(RESILIENT_WHEEL_TOML), "irregularity": "profile",
                    "profile_file": str(profile)})
    _no_file_access(monkeypatch)
    s = Scenario(vehicle=VehicleSection(vehicle_file=str(RESILIENT_WHEEL_TOML), spec=spec),
                 irregularity=IrregularitySection(kind="profile", profile_file=str(profile),
                                                  profile=loaded.irregularity.profile))
    assert s == loaded and s.n_masses == 4 and s.P0 == loaded.P0 and s.vehicle.linear.M.shape == (4, 4)
    assert s.irregularity.model(1.0) == pytest.approx(1e-4)
    with pytest.raises(ValueError, match="`vehicle_file` is not read"):
        VehicleSection(vehicle_file=str(RESILIENT_WHEEL_TOML))
    with pytest.raises(ValueError, match="`profile_file` is not read"):
        IrregularitySection(kind="profile", profile_file=str(profile))


def test_missing_files_are_one_line_errors_naming_the_key(tmp_path: Path) -> None:
    cases = {"vehicle_file": {"vehicle_file": str(tmp_path / "nope.toml")},
             "profile_file": {"irregularity": "profile", "profile_file": str(tmp_path / "nope.csv")},
             "vehicle_fmu": {"vehicle_fmu": str(tmp_path / "nope.fmu")}}
    for key, data in cases.items():
        with pytest.raises(ScenarioError) as err:
            build(data)
        assert err.value.key == key and "\n" not in str(err.value) and "nope" in str(err.value)
    build({"profile_file": str(tmp_path / "nope.csv")})  # read only when irregularity = "profile", as before
