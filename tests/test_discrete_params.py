"""The discrete track's parameters: defaults = the shipped ballasted-uic60 file, one-line errors."""
from __future__ import annotations

import tomllib
from dataclasses import fields
from pathlib import Path

import pytest

from track_model.discrete.params import DiscreteTrackParams, RailKind

TRACK_FILE = Path(__file__).resolve().parents[1] / "wheelrail/model/tracks/ballasted-uic60.toml"


def test_defaults_are_the_shipped_track_file():
    """The file holds the scenario keys of the discrete track (wheelrail.model.scenario_sections.DISCRETE_KEYS)."""
    from wheelrail.model.scenario_sections import DISCRETE_KEYS

    data = tomllib.loads(TRACK_FILE.read_text())
    assert data.pop("name") == "ballasted-uic60"
    assert set(DISCRETE_KEYS) == {f.name for f in fields(DiscreteTrackParams)}
    assert set(data) == set(DISCRETE_KEYS.values())
    assert DiscreteTrackParams(**{name: data[key] for name, key in DISCRETE_KEYS.items()}) == DiscreteTrackParams()


@pytest.mark.parametrize("name, value, unit, rng", [
    ("d", 0.0, "m", "> 0"), ("E", -1.0, "Pa", "> 0"), ("kappa", 1.5, "1", "<= 1"),
    ("beta_r", -1e-6, "s", ">= 0"), ("k_p", float("inf"), "N/m", "> 0"),
    ("m_s", "heavy", "kg", "> 0"), ("c_b", float("nan"), "N.s/m", ">= 0"),
])
def test_invalid_values_name_the_field_unit_and_range(name, value, unit, rng):
    with pytest.raises(ValueError) as err:
        DiscreteTrackParams(**{name: value})
    msg = str(err.value)
    assert "\n" not in msg and f"`{name}`" in msg and unit in msg and rng in msg


def test_rail_kind_accepts_its_values_only():
    assert DiscreteTrackParams(rail="euler-bernoulli").rail is RailKind.EULER_BERNOULLI
    assert DiscreteTrackParams(rail="euler-bernoulli").shear_flexibility == 0.0
    with pytest.raises(ValueError, match="`rail` must be one of"):
        DiscreteTrackParams(rail="rayleigh")


def test_ring_sizes_are_checked():
    from track_model.discrete.cell import bloch_wavenumbers, build_cell

    with pytest.raises(ValueError, match="`n_bays` must be an integer >= 1"):
        bloch_wavenumbers(DiscreteTrackParams(), 2.5)
    with pytest.raises(ValueError, match="`n_el` must be an integer >= 1"):
        build_cell(DiscreteTrackParams(), 0)
