"""The scenario's sections: the one table of flat key -> section, the flat dicts, and the files
read once, by the I/O layer, before the sections are built (the model layer opens no file)."""
from __future__ import annotations

import builtins
import io
from pathlib import Path

import pytest

import wheelrail
from conftest import RESILIENT_WHEEL_TOML
from fmu_src.parameter_files import read_parameter_files
from wheelrail import files
from wheelrail.errors import ScenarioError
from wheelrail.io import scenario_files
from wheelrail.io.scenario_files import from_keys, load_vehicle_toml, read_inputs, replaced
from wheelrail.model.scenario import FIELD_NAMES, FIELD_TYPES, KEYS, Scenario, build
from wheelrail.model.scenario_inputs import Inputs
from wheelrail.model.scenario_sections import IrregularitySection, VehicleSection
from wheelrail.model.vehicle_fmu import VEHICLE_FMU_KEYS


def test_every_flat_key_lives_in_one_section_field_and_comes_back_flat() -> None:
    s = wheelrail.builtin("bogie-fig8c")
    assert FIELD_NAMES == ("name", "description", *KEYS) and set(FIELD_TYPES) == set(FIELD_NAMES)
    assert len(set(KEYS.values())) == len(KEYS)  # no two keys share a field
    flat = s.to_dict()
    assert list(flat) == [k for k in FIELD_NAMES if k not in VEHICLE_FMU_KEYS]  # the order of the flat dicts
    for key, (section, name) in KEYS.items():
        assert s.get(key) is getattr(getattr(s, section), name)
    assert from_keys(flat) == s == build(flat, s.inputs())
    assert s.replace(v=80.0).track.v == 80.0 == s.replace(v=80.0).get("v")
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
    monkeypatch.setattr(scenario_files, "read_inputs", refuse)
    monkeypatch.setattr(builtins, "open", refuse)
    monkeypatch.setattr(io, "open", refuse)
    monkeypatch.setattr(Path, "open", refuse)
    monkeypatch.setattr(Path, "read_bytes", refuse)
    monkeypatch.setattr(Path, "read_text", refuse)


def test_sections_hold_what_was_read_and_open_no_file(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    spec = load_vehicle_toml(RESILIENT_WHEEL_TOML)
    profile = tmp_path / "p.csv"
    profile.write_text("x,z\n0,0\n1,1e-4\n2,0\n")
    loaded = from_keys({"vehicle_file": str(RESILIENT_WHEEL_TOML), "irregularity": "profile",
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
            from_keys(data)
        assert err.value.key == key and "\n" not in str(err.value) and "nope" in str(err.value)
    from_keys({"profile_file": str(tmp_path / "nope.csv")})  # read only when irregularity = "profile", as before


def _with_files(tmp_path: Path) -> dict:
    profile = tmp_path / "p.csv"
    profile.write_text("x,z\n0,0\n1,1e-4\n2,0\n")
    return {"vehicle_file": str(RESILIENT_WHEEL_TOML), "irregularity": "profile", "profile_file": str(profile),
            "track_model": "discrete", "track_file": "ballasted-uic60.toml", "pad_k": 1.5e8}


def test_the_model_opens_no_file_when_handed_what_the_files_hold(monkeypatch: pytest.MonkeyPatch,
                                                                 tmp_path: Path) -> None:
    data = _with_files(tmp_path)
    inputs, expected = read_inputs(data), from_keys(data)  # the I/O layer reads
    _no_file_access(monkeypatch)
    s = build(data, inputs)
    assert s == expected and s.vehicle.spec == expected.vehicle.spec and s.track.discrete.k_p == 1.5e8
    assert s.irregularity.profile == expected.irregularity.profile and s.n_masses == 4
    assert s.track.file_values == expected.track.file_values and "sleeper_spacing" in s.track.file_values
    changed = s.replace(v=80.0)  # the file keys unchanged: what was read is kept
    assert changed.track.v == 80.0 and changed.vehicle.spec is s.vehicle.spec and changed.inputs() == s.inputs()
    assert s.replace(vehicle_file="", irregularity="none").vehicle.spec is None  # a file key unset: nothing to read


def test_a_file_key_without_its_contents_is_a_one_line_error_naming_it(tmp_path: Path) -> None:
    data = _with_files(tmp_path)
    fmu = tmp_path / "Their.fmu"
    fmu.write_bytes(b"")
    for key, value in (*((k, data[k]) for k in ("vehicle_file", "profile_file", "track_file")),
                       ("vehicle_fmu", str(fmu))):
        keys = {**({"irregularity": "profile"} if key == "profile_file" else {}),
                **({"track_model": "discrete"} if key == "track_file" else {}), key: value}
        for inputs in (None, Inputs(read={k: "other.file" for k in keys})):
            with pytest.raises(ScenarioError, match=rf"^scenario key `{key}`: the file '.*' was not read") as err:
                build(keys, inputs)
            assert err.value.key == key and "\n" not in str(err.value)
            assert "wheelrail.io.scenario_files" in str(err.value)
    s = from_keys(data)
    with pytest.raises(ScenarioError, match=r"^scenario key `vehicle_file`: the file 'two_wheels_100kN.toml' was not"):
        s.replace(vehicle_file="two_wheels_100kN.toml")  # a changed file key: the model does not read it
    with pytest.raises(ScenarioError, match=r"^scenario key `profile_file`: the file") as err:
        s.replace(irregularity="none").replace(irregularity="profile")  # the profile was dropped with the kind
    assert err.value.key == "profile_file"
    two = replaced(s, vehicle_file="two_wheels_100kN.toml")  # the I/O layer's replace reads it
    assert two.n_contacts == 2 and two.irregularity.profile == s.irregularity.profile


def test_the_fmu_slaves_read_their_parameter_files_as_the_io_layer_does(tmp_path: Path) -> None:
    data = _with_files(tmp_path)
    theirs, ours = read_parameter_files(data), read_inputs(data)
    assert (theirs.profile, theirs.track, theirs.read) == (ours.profile, ours.track, ours.read)
    assert theirs.spec == ours.spec and build(data, theirs) == build(data, ours)
