"""Random track irregularity and wheel flats in scenarios (issue 13): what the track feeds the
contact against independent evaluations of the profiles, both backends bit for bit, the
refusals, the loss-of-contact speed on a flat against closed forms, and the impact's step
convergence.  The spectra and realisations themselves are tested in tests/test_spectra.py and
tests/test_random_irregularity.py (variance = band integral, Welch PSD per octave, seeds
uncorrelated, bits reproducible across processes), the flat's shape in tests/test_wheel_flat.py.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import wheelrail
from track_model.irregularity import Corrugation, RampedIrregularity
from track_model.random_irregularity import RandomIrregularity
from track_model.wheel_flat import WheelFlat, impact_threshold_speed
from wheelrail.cli import main
from wheelrail.errors import ScenarioError
from wheelrail.model.irregularities import random_profile


def _run(s, backend: str = "direct"):
    """``s`` in-process, or through the Python FMUs (the in-process backend's own code: the same bits)."""
    return wheelrail.run_scenario(s, backend=backend, fmus="python" if backend == "fmu" else None).result


def test_the_track_feeds_the_realisation_under_each_wheel() -> None:
    """z under wheel i at x_i = v t - a_i is the seed's realisation, by the exact harmonic sum
    (no grid), faded in over psd_ramp = 10 m, within the tabulation's stated error bound; summed
    with the corrugation when both are set; the same seed gives the same bits, another seed
    another profile."""
    s = wheelrail.builtin("bogie-fig8c").replace(psd="fra-5", seed=7, tend=0.4, x_obs=[])
    r = _run(s)
    irr = s.irregularity
    exact = RampedIrregularity(RandomIrregularity("fra-5", 7, irr.lambda_min, irr.lambda_max), irr.psd_ramp)
    bound = random_profile("fra-5", 7, s.irregularity.lambda_min, s.irregularity.lambda_max).error_bound
    corrugation = Corrugation(s.irregularity.e, s.irregularity.x_z1, s.irregularity.x_z2, s.irregularity.wavelength)
    assert bound < 5e-9  # lambda_min/32: 2e-5 of the static Hertz compression (1e-4 m)
    for i, a in enumerate(s.trailing):
        x = s.track.v * r.t - a
        want = np.array([exact(xx) + corrugation(xx) for xx in x])
        assert np.max(np.abs(r.z[i] - want)) <= bound + 1e-15
    assert np.std(r.z) > 1e-3  # fra-5 over 1-120 m: millimetres
    again = _run(s)
    assert np.array_equal(again.z, r.z)
    other = _run(s.replace(seed=8))
    assert np.corrcoef(other.z[0], r.z[0])[0, 1] < 0.9


def test_a_flat_moves_with_its_wheel() -> None:
    """A flat on the bogie's rear wheel only: its z is the haversine dip at that wheel's own
    position, every revolution; the front wheel sees a smooth rail."""
    s = wheelrail.builtin("bogie-fig8c").replace(irregularity="none", tend=0.2, x_obs=[],
                                                 flat_length=[0.0, 0.1], flat_x0=[0.0, 3.0], step=5e-5)
    r = _run(s)
    flat = WheelFlat(0.1, s.irregularity.wheel_radius, None, 3.0)
    assert np.array_equal(r.z[0], np.zeros_like(r.t))
    # the track evaluates the scalar flat (math.cos), values() numpy's: their last bits may differ.
    # Just after the leading edge s = x - x0 is ~1e-3 m from x ~ 3 m, so it carries ulp(3)/s ~ 4e-13
    # relative rounding, and z ~ s^2 twice that: 1e-10 relative, and 1e-16 d near the edges
    np.testing.assert_allclose(r.z[1], flat.values(s.track.v * r.t - 2.5), rtol=1e-10, atol=1e-16 * flat.depth)
    assert np.count_nonzero(r.z[1]) > 10 and r.z[1].max() == pytest.approx(flat.depth, rel=1e-3)


@pytest.mark.parametrize("changes", [
    dict(irregularity="psd", psd="ore-high", seed=5, tend=0.08),
    dict(psd="fra-6", seed=2, tend=0.08, flat_length=[0.0, 0.1], flat_x0=[0.0, 3.0]),
])
def test_both_backends_give_the_same_bits(changes, tmp_path, monkeypatch) -> None:
    """The realisation is tabulated on a fixed grid and the flats are Track.fmu parameters, so
    the FMUs (which do not know the vehicle) feed the contact the very same values."""
    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path))
    s = wheelrail.builtin("bogie-fig8c-dynamic").replace(x_obs=[], **changes)
    direct, fmu = _run(s), _run(s, "fmu")
    assert np.array_equal(direct.z, fmu.z) and np.array_equal(direct.P, fmu.P)


def test_wheel_flat_builtin_both_backends(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path))
    s = wheelrail.builtin("wheel-flat-dynamic").replace(tend=0.2)
    direct, fmu = _run(s), _run(s, "fmu")
    assert np.array_equal(direct.P, fmu.P) and np.array_equal(direct.w, fmu.w)
    assert direct.P.max() > 2.5 * s.P0 and direct.P.min() == 0.0  # the impact after a flight


def test_impact_peak_converges_with_the_step() -> None:
    """The first impact's peak (t = 0.168 s) at 2e-5, 1e-5, 5e-6 s: changes 8.5e-4 and 1.9e-4 P0
    (ratio 4.4: second order), so the Richardson value is good to ~1e-4; the built-in's 8e-5 s
    is within 0.3 % of it (its sampled maximum, measured 0.04 %)."""
    peaks = []
    for step in (2e-5, 1e-5, 5e-6):
        s = wheelrail.builtin("wheel-flat-dynamic").replace(tend=0.2, step=step)
        peaks.append(_run(s).P.max() / s.P0)
    d1, d2 = peaks[0] - peaks[1], peaks[1] - peaks[2]
    assert 2.5 < d1 / d2 < 6.0 and abs(d2) < 5e-4
    extrapolated = peaks[2] - d2 / 3.0
    coarse = wheelrail.builtin("wheel-flat-dynamic").replace(tend=0.2)
    assert _run(coarse).P.max() / coarse.P0 == pytest.approx(extrapolated, rel=3e-3)


def _threshold(contact: str, step: float = 2e-5) -> float:
    """Speed / v_c at which the contact force first reaches 0 on a 60 mm flat: the wheel alone
    (1125 kg, its own weight), a track 1e5 times stiffer than Table 1's; bisection, 10 halvings."""
    base = wheelrail.builtin("paper-fig8c").replace(
        m=[1125.0], k=[], c_vehicle=[], gravity="each", initial="static", irregularity="none", K0=4.08e11,
        flat_length=[0.06], flat_x0=[0.05], wheel_radius=0.46, step=step, contact=contact)
    vc = impact_threshold_speed(WheelFlat(0.06, 0.46, None, 0.05), base.P0, 1125.0)
    lo, hi = 0.5 * vc, 1.2 * vc
    for _ in range(10):
        v = 0.5 * (lo + hi)
        s = base.replace(v=v, tend=step * round((0.05 + 0.12) / v / step))
        if _run(s).P[0, 1:].min() <= 0.0:
            hi = v
        else:
            lo = v
    return 0.5 * (lo + hi) / vc


def test_loss_of_contact_speed_on_a_flat() -> None:
    """The rigid-rail criterion 2 pi^2 d v^2 / L^2 = P0/m (v_c = 1.91 m/s here) assumes the
    contact force follows the demanded acceleration instantly.  Any compliance (the rail, the
    contact) makes it a step load on a spring: the haversine's z'' jumps from 0 to its peak at
    the flat's edge, the spring overshoots, and the force reaches 0 earlier, by a factor that
    does not depend on the stiffness: 1/sqrt(2) for a linear spring (a permanent contact on the
    track), sqrt(3/5) for the Hertz law on a rigid rail (energy balance: track_model/wheel_flat.py).
    Measured 0.7072 and 0.7824 (1 %: the peak acceleration is not held exactly constant over a
    swing); tolerances 1 % and 2 %."""
    assert _threshold("permanent") == pytest.approx(1 / math.sqrt(2), rel=0.01)
    assert _threshold("hertz") == pytest.approx(math.sqrt(3 / 5), rel=0.02)


@pytest.mark.parametrize("changes, key, words", [
    (dict(irregularity="psd"), "psd", "must name a spectrum"),
    (dict(irregularity="psd", psd="fra-9"), "psd", "fra-1, fra-2"),
    (dict(irregularity="none", psd="fra-4"), "irregularity", 'use irregularity = "psd"'),
    (dict(irregularity="psd", psd="fra-4", seed=-1), "seed", ">= 0"),
    (dict(irregularity="psd", psd="fra-4", lambda_min=0.05), "lambda_min", "steps per wavelength"),
    (dict(irregularity="psd", psd="fra-4", lambda_max=0.5), "lambda_max", "> lambda_min"),
    (dict(flat_length=[0.005]), "flat_length", "fewer than 10"),
    (dict(flat_length=[0.06, 0.06]), "flat_length", "at most one length per wheel (1)"),
    (dict(flat_length=[0.06], flat_depth=[0.1]), "flat_depth", "radius/20"),
    (dict(flat_depth=[0.001]), "flat_depth", "needs `flat_length`"),
    (dict(flat_length=[0.06], wheel_radius=0.0), "wheel_radius", "> 0 m"),
])
def test_bad_keys_are_refused_naming_them(changes, key, words, tmp_path: Path, capsys) -> None:
    with pytest.raises(ScenarioError, match=re.escape(words)) as err:
        wheelrail.builtin("paper-fig8c").replace(**changes)
    assert err.value.key == key
    scenario = tmp_path / "bad.toml"
    scenario.write_text('scenario = "paper-fig8c"\n' + "".join(
        f"{k} = {v!r}\n".replace("'", '"') for k, v in changes.items()))
    assert main(["run", str(scenario), "--backend", "direct", "--out", str(tmp_path / "o")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and f"`{key}`" in lines[0]


def test_flat_keys_have_one_spelling() -> None:
    """Wheels without a flat at the end and all-zero depths or positions are left out, so a
    scenario compares equal however it was written (and comes back equal from the FMUs' values)."""
    a = wheelrail.builtin("bogie-fig8c").replace(flat_length=[0.1, 0.0], flat_depth=[0.0, 0.0], flat_x0=[2.0, 0.0])
    b = wheelrail.builtin("bogie-fig8c").replace(flat_length=[0.1], flat_x0=[2.0])
    assert a == b and a.irregularity.flat_depth == ()
