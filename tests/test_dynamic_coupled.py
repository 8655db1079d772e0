"""The coupled model with the dynamic track (moving Green's function, issue 4).

* Fig. 5 (paper Section 3) against the independent long-finite-beam reference
  (tests/reference/finite_beam.py: modal superposition, monolithic trapezoid).
* Stability and convergence under step refinement for all three contact laws.
"""
from __future__ import annotations

import numpy as np
import pytest

from wheelrail.errors import ConvergenceError
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin

from wheelrail.report.finite_beam import fig5_reference


def _fig5_errors(name: str) -> tuple[float, float]:
    s = builtin(name)
    res = run_scenario(s, backend="direct").result
    t, w0, w1, _ = fig5_reference()
    ws = s.w_static  # m1 g alpha(0; v): N = 1, so P0 = m1 g
    e0 = np.max(np.abs(res.w0 - np.interp(res.t, t, w0))) / ws
    e1 = np.max(np.abs(res.w[0] - np.interp(res.t, t, w1))) / ws
    return float(e0), float(e1)


def test_fig5_dynamic_track_matches_finite_beam_reference():
    """w0_bar and w1_bar within 0.01 over the whole 0.6 s (measured: about 6e-5 and 2e-4)."""
    e0, e1 = _fig5_errors("paper-fig5")
    assert e0 < 0.01 and e1 < 0.01, (e0, e1)


def test_fig5_quasi_static_track_misses_the_rail_inertia():
    """The paper's Eq. 5 track has no rail mass: the oscillator rings at a different
    frequency, and the normalised deflections differ from the beam by tenths."""
    e0, e1 = _fig5_errors("paper-fig5-quasistatic")
    assert e0 > 0.1 and e1 > 0.3


def _refinement(name: str, steps=(2e-4, 1e-4, 5e-5), tend: float = 0.3) -> list[float]:
    """Max change of w0_bar between successive step halvings, on the coarse grid."""
    prev, diffs = None, []
    for h in steps:
        s = builtin(name).replace(step=h, tend=tend)
        res = run_scenario(s, backend="direct").result
        assert np.all(np.isfinite(res.w0)) and np.all(np.isfinite(res.P))
        w = res.w0[0, :: int(round(steps[0] / h))] / s.w_static
        if prev is not None:
            diffs.append(float(np.max(np.abs(w - prev))))
        prev = w
    return diffs


@pytest.mark.parametrize(
    "name, order",
    [
        ("paper-fig5", 2),  # linear (bilateral spring) contact
        ("paper-fig7c-dynamic", 2),  # Hertz contact over the corrugation
        ("paper-fig7a-dynamic", 1),  # rigid permanent contact: P held at the step end
    ],
)
def test_dynamic_track_converges_under_step_refinement(name, order):
    diffs = _refinement(name)
    ratio = diffs[0] / diffs[1]
    assert 2 ** order * 0.85 < ratio < 2 ** order * 1.15, (diffs, ratio)


def test_rigid_permanent_contact_with_linear_hold_is_unstable():
    """Why the permanent-contact dynamic built-ins use track_hold = "end": with P linear
    over the step, the first-kind problem for P has a growing (-1)^n mode."""
    s = builtin("paper-fig8a-dynamic").replace(track_hold="linear", step=1e-4, tend=0.2)
    with pytest.raises(ConvergenceError):
        run_scenario(s, backend="direct")
