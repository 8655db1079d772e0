"""The co-simulated quasi-static model against an independent monolithic reference.

The reference (tests/reference/monolithic.py) integrates the same equations with
solve_ivp (DOP853, rtol 1e-10) and solves the Hertz/track relation inside the right-hand
side; it shares no code with the package.  The paper's normalised deflections must agree
within 1e-3 over the whole 0.6 s at the default communication step.
"""
from __future__ import annotations

import numpy as np
import pytest

from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin

from reference.monolithic import paper_case, reference_run

CASES = ("fig7a", "fig7b", "fig7c", "fig8a", "fig8b", "fig8c")


def max_bar_error(name: str, **changes) -> float:
    s = builtin(f"paper-{name}").replace(**changes) if changes else builtin(f"paper-{name}")
    res = run_scenario(s, backend="direct").result
    ref = reference_run(**{**paper_case(name), "t_end": float(res.t[-1])}, t_eval=res.t)
    ws = s.w_static
    err = np.max(np.abs(res.w0 - ref["w0"])) / ws
    for i in range(s.n_masses):
        err = max(err, np.max(np.abs(res.w[i] - ref["x"][i])) / ws)
    return float(err)


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("coupling", ["iterate", "loop-solve"])
def test_builtin_matches_monolithic_reference(name, coupling):
    assert max_bar_error(name, coupling=coupling) < 1e-3


def test_convergence_order_in_the_communication_step():
    """Error against the reference for h, h/2, h/4 on the undamped Hertz case (the
    hardest: its ~24 Hz wheel mode rings undamped).  The converged coupling equals the
    trapezoidal rule on the monolithic system, so the order is 2."""
    steps = (2e-4, 1e-4, 5e-5)
    errs = [max_bar_error("fig7b", step=h, tend=0.3) for h in steps]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.9) and np.all(orders < 2.1), (errs, orders)


def test_contact_loss_and_impact_match_the_reference():
    """A 2 mm corrugation makes the undamped wheel lift off twice (reference: 0.2481–0.2513 s
    and 0.3692–0.3715 s).  The bracketed quasi-Newton update converges through the loss and
    the impact; the deflections agree within 1e-3 and the intervals within a step."""
    from wheelrail.io.results import contact_loss_intervals

    s = builtin("paper-fig7c").replace(e=2e-3, tend=0.4)
    res = run_scenario(s, backend="direct").result
    ref = reference_run(**{**paper_case("fig7c"), "corrugation": (2e-3, 20.0, 40.0, 1.0), "t_end": 0.4}, t_eval=res.t)
    ws = s.w_static
    assert np.max(np.abs(res.w0 - ref["w0"])) / ws < 1e-3
    assert max(np.max(np.abs(res.w[i] - ref["x"][i])) for i in range(3)) / ws < 1e-3
    ours = contact_loss_intervals(res.t, res.P[0])
    theirs = ref["loss_intervals"]
    assert len(ours) == len(theirs) == 2
    for (a, b), (ra, rb) in zip(ours, theirs):
        assert abs(a - ra) <= s.run.step and abs(b - rb) <= s.run.step
    assert res.iterations[1:].max() <= 20
