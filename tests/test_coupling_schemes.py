"""Coupling schemes against fake subsystems, and the plain fixed point on the real loop."""
from __future__ import annotations

import numpy as np
import pytest

from wheelrail.cosim.coupling.config import CouplingConfig
from wheelrail.errors import ConvergenceError
from wheelrail.cosim.master import RunPlan, simulate
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin


class FakeTrack:
    """u = a * P + z(t): a quasi-static spring, stateless except the clock."""

    name, input_names = "fake-track", ("P",)

    def __init__(self, a: float) -> None:
        self.a, self.P, self.t = a, 0.0, 0.0

    def set_inputs(self, values):
        (self.P,) = values

    def get_outputs(self, names):
        w0 = self.a * self.P
        z = 1e-4 * np.sin(10.0 * self.t)
        vals = {"w0": w0, "z": z, "u_rail": w0 + z}
        return [vals[n] for n in names]

    def start(self):
        pass

    def do_step(self, t, h):
        self.t = t + h

    def get_state(self):
        return self.t

    def set_state(self, s):
        self.t = s

    def free_state(self, s):
        pass

    def terminate(self):
        pass


class FakeVehicle:
    """P = k (W - u) with a fixed wheel position W: a linear spring against the rail."""

    name, input_names = "fake-vehicle", ("u_rail",)

    def __init__(self, k: float, W: float) -> None:
        self.k, self.W, self.u = k, W, 0.0

    def set_inputs(self, values):
        (self.u,) = values

    def get_outputs(self, names):
        vals = {"P": self.k * (self.W - self.u), "w[1]": self.W}
        return [vals[n] for n in names]

    def start(self):
        pass

    def do_step(self, t, h):
        pass

    def get_state(self):
        return None

    def set_state(self, s):
        pass

    def free_state(self, s):
        pass

    def terminate(self):
        pass


def exact_P(track: FakeTrack, veh: FakeVehicle, t: float) -> float:
    z = 1e-4 * np.sin(10.0 * t)
    return veh.k * (veh.W - z) / (1.0 + veh.k * track.a)


@pytest.mark.parametrize("mode", ["iterate", "loop-solve"])
@pytest.mark.parametrize(
    "ordering, update", [("gauss-seidel", "aitken"), ("gauss-seidel", "iqn-ils"), ("jacobi", "iqn-ils")]
)
def test_schemes_solve_the_loop_exactly(mode, ordering, update):
    tr, ve = FakeTrack(5e-8), FakeVehicle(1.4e9, 1e-3)  # loop gain 70
    cfg = CouplingConfig(mode=mode, ordering=ordering, update=update, rtol=1e-12, atol_u=1e-20)
    res = simulate(tr, ve, RunPlan(1, cfg, 0.0, 0.01, 1e-3, P_scale=1e5, u_scale=5e-3))
    expected = [exact_P(tr, ve, t) for t in res.t]
    # converged: the last update moved P by <= rtol |P| = 1e-12 |P|; through a loop of gain 70
    # the root may still be up to (1 + 70) such steps away: 7.1e-11 (measured <= 2.1e-11)
    np.testing.assert_allclose(res.P[0], expected, rtol=7.1e-11)
    assert res.iterations[1:].max() <= 8


def test_aitken_with_jacobi_is_refused():
    with pytest.raises(ValueError, match="aitken"):
        CouplingConfig(update="aitken", ordering="jacobi")


def test_non_convergence_is_an_error_with_time_iterations_and_history():
    tr, ve = FakeTrack(5e-8), FakeVehicle(1.4e9, 1e-3)
    cfg = CouplingConfig(update="fixed-point", max_iterations=6, atol_P=1e-6)
    with pytest.raises(ConvergenceError) as info:
        simulate(tr, ve, RunPlan(1, cfg, 0.0, 0.01, 1e-3, P_scale=1e5, u_scale=5e-3))
    err = info.value
    assert err.t == 0.0 and err.iterations == 6 and len(err.residuals) == 6
    assert min(err.residuals) > 1e6  # residual/tolerance never approaches 1: gain 70 diverges
    assert "t = 0 s" in str(err) and "6 iterations" in str(err)


def test_non_convergence_warns_and_flags_when_asked(caplog):
    tr, ve = FakeTrack(5e-8), FakeVehicle(1.4e9, 1e-3)
    cfg = CouplingConfig(update="relaxation", omega=0.005, max_iterations=3, on_nonconvergence="warn")
    res = simulate(tr, ve, RunPlan(1, cfg, 0.0, 0.005, 1e-3, P_scale=1e5, u_scale=5e-3))
    assert res.flagged.all() and res.status == "warning"
    assert "not converged" in caplog.text


def test_plain_fixed_point_diverges_on_quasi_static_hertz():
    """Loop gain k_H alpha(0) ~ 70 (Table 1): the plain fixed point cannot converge.

    With the Hertz law's loss of contact the iterates do not blow up to infinity: they
    lock into a 2-cycle (no force <-> far too much force), far from any tolerance."""
    s = builtin("paper-fig7b").replace(update="fixed-point", tend=0.01, step=1e-4, max_iterations=30)
    with pytest.raises(ConvergenceError) as info:
        run_scenario(s, backend="direct")
    hist = info.value.residuals
    assert info.value.t == pytest.approx(1e-4)  # the first step already fails
    assert min(hist[5:]) > 1e6  # residual/tolerance stays huge: no convergence at all
    # the same step converges with the accelerated update
    run_scenario(s.replace(update="iqn-ils"), backend="direct")


def test_accelerated_updates_need_few_iterations_on_the_paper_cases():
    """Mean <= 4 iterations per step at rtol 1e-10 on Fig. 7c and 8c (both updates, both modes)."""
    for name in ("paper-fig7c", "paper-fig8c"):
        for update in ("aitken", "iqn-ils"):
            for mode in ("iterate", "loop-solve"):
                s = builtin(name).replace(update=update, coupling=mode, rtol=1e-10, tend=0.3)
                res = run_scenario(s, backend="direct").result
                assert res.iterations[1:].mean() <= 4.0, (name, update, mode)


def test_modes_and_orderings_converge_to_the_same_answer():
    base = builtin("paper-fig7c").replace(tend=0.3)
    ref = run_scenario(base, backend="direct").result
    for changes in ({"coupling": "loop-solve"}, {"ordering": "jacobi"}, {"update": "aitken"}):
        res = run_scenario(base.replace(**changes), backend="direct").result
        scale = base.w_static
        assert np.max(np.abs(res.w0 - ref.w0)) / scale < 1e-8, changes
        assert np.max(np.abs(res.w - ref.w)) / scale < 1e-8, changes


def test_convergence_error_survives_pickling():
    import pickle

    err = pickle.loads(pickle.dumps(ConvergenceError(0.25, 7, [3.0, 2.0, 1.5])))
    assert (err.t, err.iterations, err.residuals) == (0.25, 7, [3.0, 2.0, 1.5])
    assert "t = 0.25 s" in str(err)
