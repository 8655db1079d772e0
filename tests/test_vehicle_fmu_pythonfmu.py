"""A nonlinear vehicle FMU written with pythonfmu, independently of wheelrail (issue 15).

ProgressiveVehicle (:data:`SLAVE` below) is the paper's 3-mass chain with a progressive primary
spring, F = k_p d (1 + (d / d_ref)^2) (d = wheel minus bogie displacement), on a Hertz contact.
Its own names (``rail`` in, ``Fc``, ``x_wheel``, ``x_bogie``, ``x_body`` out) and its own scheme:
the input set before do_step(t, h) is the rail deflection at t + h, interpolated linearly from
the previous one over the step (step-end semantics), RK4; it declares no direct feedthrough and
saves its state.  So wheelrail couples it by step iteration with rollback (coupling = "iterate",
``input_semantics = "step-end"`` in its map) and refuses the loop solve.

The reference is a direct monolithic solve written here: the same equations with the
quasi-static track w0 = alpha(0) P (alpha(0) by the independent quadrature of
tests/reference/monolithic.py) and Eq. 18's corrugation, the Hertz-track relation solved inside
the right-hand side, scipy's DOP853 at rtol 1e-10.

The FMU runs in wheelrail's native FMI layer (fmu_src.native, a drop-in replacement of
pythonfmu's prebuilt binary that runs any pythonfmu slave): pythonfmu 0.7's own binary reads
freed memory at process exit and can abort the test process (../shared/notes/fmi.md).  Its
Python side, the model description and the FMI behaviour are pythonfmu's.
"""
from __future__ import annotations

import math
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wheelrail.errors import InterfaceError
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin, replaced

from reference.monolithic import alpha0_quad

SLAVE = '''
import math
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

PARAMETERS = {"m_wheel": 1125.0, "m_bogie": 2000.0, "m_body": 6875.0, "k_p": 6.3e6, "d_ref": 2e-3,
              "k_s": 390e3, "c_p": 23e3, "c_s": 20e3, "C_H": 98.92e9, "g": 9.81}
OUTPUTS = ("Fc", "x_wheel", "x_bogie", "x_body")


class ProgressiveVehicle(Fmi2Slave):
    description = ("Wheel, bogie, body; progressive primary spring F = k_p d (1 + (d/d_ref)^2); Hertz contact; "
                   "displacements positive down; the weight of all three at the wheel; from rest. The input set "
                   "before do_step(t, h) is the rail deflection at t + h, interpolated linearly from the previous "
                   "one over the step (step-end semantics); RK4 with steps of at most 1e-4 s")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, value in PARAMETERS.items():
            setattr(self, name, value)
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.rail = 0.0
        self.register_variable(Real("rail", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous))
        for name in OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous))
        self.v_wheel = self.v_bogie = self.v_body = 0.0
        self.rail_before = 0.0

    def contact(self, x, u):
        xi = x - u
        return self.C_H * xi * math.sqrt(xi) if xi > 0.0 else 0.0

    def rates(self, y, u):
        x1, x2, x3, v1, v2, v3 = y
        d = x1 - x2
        f1 = self.k_p * d * (1.0 + (d / self.d_ref) ** 2) + self.c_p * (v1 - v2)
        f2 = self.k_s * (x2 - x3) + self.c_s * (v2 - v3)
        weight = (self.m_wheel + self.m_bogie + self.m_body) * self.g
        return (v1, v2, v3, (weight - self.contact(x1, u) - f1) / self.m_wheel, (f1 - f2) / self.m_bogie,
                f2 / self.m_body)

    def exit_initialization_mode(self):
        self.rail_before = self.rail
        self.Fc = self.contact(self.x_wheel, self.rail)

    def do_step(self, current_time, step_size):
        n = max(1, math.ceil(step_size / 1e-4 - 1e-9))
        dt = step_size / n
        y = (self.x_wheel, self.x_bogie, self.x_body, self.v_wheel, self.v_bogie, self.v_body)
        u0, u1 = self.rail_before, self.rail
        for k in range(n):
            ua, um, ub = (u0 + (u1 - u0) * (k + f) / n for f in (0.0, 0.5, 1.0))
            k1 = self.rates(y, ua)
            k2 = self.rates(tuple(a + 0.5 * dt * b for a, b in zip(y, k1)), um)
            k3 = self.rates(tuple(a + 0.5 * dt * b for a, b in zip(y, k2)), um)
            k4 = self.rates(tuple(a + dt * b for a, b in zip(y, k3)), ub)
            y = tuple(a + dt / 6.0 * (p + 2.0 * q + 2.0 * r + s) for a, p, q, r, s in zip(y, k1, k2, k3, k4))
        self.x_wheel, self.x_bogie, self.x_body, self.v_wheel, self.v_bogie, self.v_body = y
        self.rail_before = u1
        self.Fc = self.contact(self.x_wheel, u1)
        return all(math.isfinite(a) for a in y)

    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state.update(v_wheel=self.v_wheel, v_bogie=self.v_bogie, v_body=self.v_body, rail_before=self.rail_before)
        return state

    def _set_fmu_state(self, state):
        for name, value in state.items():
            setattr(self, name, value)
'''
#: Units and (no) dependencies pythonfmu 0.7 does not write: added to its modelDescription.xml.
UNITS = {"rail": "m", "Fc": "N", "x_wheel": "m", "x_bogie": "m", "x_body": "m", "m_wheel": "kg", "m_bogie": "kg",
         "m_body": "kg", "k_p": "N/m", "d_ref": "m", "k_s": "N/m", "c_p": "N.s/m", "c_s": "N.s/m", "g": "m/s2"}
MAP = {"P": "Fc", "u_rail": "rail", "outputs": ["x_wheel", "x_bogie", "x_body"], "input_semantics": "step-end"}
P0 = 98100.0  # (m_wheel + m_bogie + m_body) g [N]
#: Second order (input interpolated over the step, RK4 inside, the iteration converged): each
#: halving of the step must divide the error by 4 +- 15 %.
ORDER_RANGE = (1.8, 2.2)
#: The issue's 1e-3 in w0_bar, at h = 1e-4 s (measured 5.8e-4; 1.4e-4 at 5e-5 s).
TOLERANCE_1E4 = 1e-3


def _fix_model_description(fmu: Path) -> None:
    """Declare units, and that no output depends directly on the input (pythonfmu lists the
    outputs without dependencies, which FMI 2.0 reads as "on every input")."""
    with zipfile.ZipFile(fmu) as z:
        members = {name: z.read(name) for name in z.namelist()}
    root = ET.fromstring(members["modelDescription.xml"])
    index = {}
    for i, sv in enumerate(root.iter("ScalarVariable"), start=1):
        index[sv.get("name")] = i
        if sv.get("name") in UNITS:
            next(iter(sv)).set("unit", UNITS[sv.get("name")])
    for unknown in root.iterfind("ModelStructure/Outputs/Unknown"):
        unknown.set("dependencies", "")
    definitions = ET.Element("UnitDefinitions")  # schema order: right after CoSimulation
    for unit in sorted(set(UNITS.values())):
        ET.SubElement(definitions, "Unit", name=unit)
    root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
    members["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(name, data)


@pytest.fixture(scope="module")
def progressive_fmu(tmp_path_factory) -> Path:
    from pythonfmu import FmuBuilder

    from fmu_src.native import install_native_library, unavailable_reason

    if unavailable_reason() is not None:
        pytest.skip(f"no native FMI layer here: {unavailable_reason()}")
    folder = tmp_path_factory.mktemp("progressive")
    script = folder / "test_progressive_vehicle_slave.py"  # a unique module name (fmi.md)
    script.write_text(textwrap.dedent(SLAVE))
    try:
        fmu = Path(FmuBuilder.build_FMU(script, dest=folder / "ProgressiveVehicle.fmu",
                                        canGetAndSetFMUstate=True, canSerializeFMUstate=True))
    finally:  # what pythonfmu's builder leaves in this process
        while str(folder) in sys.path:
            sys.path.remove(str(folder))
        sys.modules.pop(script.stem, None)
    _fix_model_description(fmu)
    assert install_native_library(fmu)
    return fmu


def _scenario(fmu: Path, **changes):
    s = replaced(builtin("paper-fig8c"), vehicle_fmu=str(fmu), vehicle_fmu_map=MAP, vehicle_fmu_P0=P0,
                 coupling="iterate")
    return s.replace(**changes) if changes else s


# -- the monolithic reference ---------------------------------------------------------------
def monolithic(t_eval: np.ndarray, d_ref: float = 2e-3) -> np.ndarray:
    """w0(t) [m] of the same vehicle on the quasi-static track, solved in one piece."""
    m = (1125.0, 2000.0, 6875.0)
    k_p, k_s, c_p, c_s, C_H, g, v = 6.3e6, 390e3, 23e3, 20e3, 98.92e9, 9.81, 100.0
    e, x1, x2, lam = 0.35e-3, 20.0, 40.0, 1.0  # Eq. 18 as printed, positive down
    a0 = alpha0_quad()
    W = sum(m) * g

    def z(t: float) -> float:
        x = v * t
        return -0.5 * e * (1.0 - math.cos(2.0 * math.pi * x / lam)) if x1 <= x <= x2 else 0.0

    def force(s: float) -> float:  # P with P = C_H (s - a0 P)^1.5: y = sqrt(xi), a0 C_H y^3 + y^2 = s
        if s <= 0.0:
            return 0.0
        y = math.sqrt(s)  # right of the root; Newton descends monotonically (convex, increasing)
        for _ in range(60):
            f = a0 * C_H * y ** 3 + y * y - s
            y_new = y - f / (3.0 * a0 * C_H * y * y + 2.0 * y)
            if abs(y_new - y) <= 1e-15 * y:
                break
            y = y_new
        return C_H * y_new ** 3

    def rhs(t: float, q: np.ndarray) -> list[float]:
        X1, X2, X3, V1, V2, V3 = q
        P = force(X1 - z(t))
        d = X1 - X2
        f1 = k_p * d * (1.0 + (d / d_ref) ** 2) + c_p * (V1 - V2)
        f2 = k_s * (X2 - X3) + c_s * (V2 - V3)
        return [V1, V2, V3, (W - P - f1) / m[0], (f1 - f2) / m[1], f2 / m[2]]

    q = np.zeros(6)
    w0 = np.empty_like(t_eval)
    end = float(t_eval[-1])
    edges = [0.0, *(t for t in (x1 / v, x2 / v) if t < end), end]  # restart where z'' jumps
    for a, b in zip(edges, edges[1:]):
        sel = (t_eval >= a) & (t_eval <= b)
        sol = solve_ivp(rhs, (a, b), q, method="DOP853", rtol=1e-10, atol=1e-14, max_step=5e-4, dense_output=True)
        assert sol.success, sol.message
        w0[sel] = [a0 * force(X1 - z(t)) for t, X1 in zip(t_eval[sel], sol.sol(t_eval[sel])[0])]
        q = sol.y[:, -1]
    return w0


@pytest.fixture(scope="module")
def reference() -> tuple[np.ndarray, np.ndarray]:
    t = 5e-5 * np.arange(round(0.6 / 5e-5) + 1)
    return t, monolithic(t)


def test_converges_to_the_monolithic_solve_at_second_order(progressive_fmu, reference) -> None:
    t_ref, w0_ref = reference
    errors = []
    for h in (1e-4, 5e-5):
        s = _scenario(progressive_fmu, step=h)
        r = run_scenario(s, backend="direct").result
        every = round(h / 5e-5)
        assert np.allclose(r.t, t_ref[::every], rtol=0, atol=1e-12)
        errors.append(float(np.max(np.abs(r.w0 - w0_ref[::every])) / s.w_static))
        assert r.status == "ok" and np.all(r.P[0, 1:] > 0)
    order = math.log2(errors[0] / errors[1])
    print(f"\nprogressive vehicle FMU vs monolithic, max |w0_bar error|: {errors} (order {order:.3f})")
    assert errors[0] < TOLERANCE_1E4, errors
    assert ORDER_RANGE[0] < order < ORDER_RANGE[1], order


def test_the_spring_is_nonlinear_enough_to_matter(reference) -> None:
    """The reference with a 10x larger d_ref (nearly linear) differs by far more than the
    coupling error above (measured 0.78 in w0_bar): the test sees the nonlinearity."""
    t_ref, w0_ref = reference
    soft = monolithic(t_ref[::20], d_ref=2e-2)
    assert np.max(np.abs(soft - w0_ref[::20])) / (P0 * alpha0_quad()) > 0.5


def test_through_track_fmu(progressive_fmu, fmu_dir) -> None:
    s = _scenario(progressive_fmu, tend=0.05)
    via_fmu = run_scenario(s, backend="fmu", fmu_dir=fmu_dir)
    direct = run_scenario(s, backend="direct")
    np.testing.assert_array_equal(via_fmu.result.w0, direct.result.w0)
    assert via_fmu.notes["coupling"] == "iterate" and via_fmu.notes["input_semantics"] == "step-end"


def test_loop_solve_is_refused(progressive_fmu) -> None:
    with pytest.raises(InterfaceError, match=r'takes its input `rail` as the step-end value .* use --coupling iterate'):
        run_scenario(_scenario(progressive_fmu, coupling="loop-solve", tend=0.004), backend="direct")
    with pytest.raises(InterfaceError, match=r"`Fc` \(P\) does not depend directly on `rail` \(u_rail\)"):
        run_scenario(_scenario(progressive_fmu, coupling="loop-solve", tend=0.004,
                               vehicle_fmu_map={**MAP, "input_semantics": "sample"}), backend="direct")
