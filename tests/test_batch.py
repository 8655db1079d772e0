"""The batched engine (issue 14): every case of a batch equals run_scenario(case, "direct").

Mixed batches (speeds, wavelengths, depths, contact laws, initial states, gravity conventions,
tolerances, contact loss in some cases only, a case that fails to converge and one accepted
unconverged) on both track models; the vectorised interface updates against the scalar ones;
what the batch refuses.  The requirement is 1e-10 relative (series: to the series' largest
magnitude); on this machine the numbers are identical to the last bit.
"""
from __future__ import annotations

import numpy as np
import pytest

import wheelrail
from wheelrail.cosim.batch.updates import BatchAitken, BatchBracketed, BatchIQNILS
from wheelrail.cosim.coupling.safeguards import Bracketed
from wheelrail.cosim.coupling.updates import IQNILS, Aitken
from wheelrail.errors import ConvergenceError, ScenarioError
from wheelrail.io.results import summary
from wheelrail.model.batch import batch_key, default_batch_size
from wheelrail.run import run_batch, run_scenario, run_single
from wheelrail.sweep.cases import METRIC_KEYS
from wheelrail.io.scenario_files import replaced

RTOL = 1e-10
SERIES = ("t", "w0", "z", "u_rail", "P", "w", "iterations", "flagged")


def direct(s):
    """(summary, result) of the direct backend, or the error it raises."""
    try:
        res = run_scenario(s, backend="direct").result
    except ConvergenceError as exc:
        return exc, None
    return summary(s, res), res


def assert_equal_case(s, outcome):
    ref, res = direct(s)
    if isinstance(ref, Exception):
        assert outcome.status == "error"
        assert outcome.message == f"ConvergenceError: {ref}"
        assert outcome.error.t == ref.t and outcome.error.residuals == pytest.approx(ref.residuals, rel=RTOL)
        return
    assert outcome.status == ref["status"] and outcome.message == ref["message"]
    for key in METRIC_KEYS:
        if key != "wall_s":
            assert outcome.metrics[key] == pytest.approx(ref[key], rel=RTOL, abs=0), key
    if outcome.result is not None:
        for key in SERIES:
            a, b = getattr(outcome.result, key), getattr(res, key)
            assert a.shape == b.shape, key
            scale = max(float(np.abs(b).max()), 1e-300) if b.dtype.kind == "f" else 0
            assert np.all(np.abs(a - b) <= RTOL * scale) if b.dtype.kind == "f" else np.array_equal(a, b), key
    return ref


def mixed(base: str, tend: float, rows: list[dict]):
    s0 = wheelrail.builtin(base).replace(tend=tend, x_z1=1.0)
    return [replaced(s0, **row) for row in rows]


QUASI_STATIC = [
    dict(v=60.0, wavelength=1.0, e=0.35e-3),
    dict(v=150.0, wavelength=0.2, e=10e-3),  # loses contact
    dict(v=80.0, wavelength=0.5, e=1e-3, contact="linear"),
    dict(v=100.0, wavelength=0.3, e=1e-3, contact="permanent"),
    dict(v=90.0, wavelength=0.7, e=2e-3, initial="static", gravity="each", C_H=80e9),
    dict(v=120.0, wavelength=0.2, e=1e-3, max_iterations=3),  # fails: ConvergenceError at its time
    dict(v=110.0, wavelength=0.25, e=1e-3, max_iterations=4, on_nonconvergence="warn"),  # flagged steps
    dict(v=70.0, wavelength=0.4, e=0.5e-3, rtol=1e-8, atol_P=1e-3, extrapolation=1, reuse=0, bracket=False),
    dict(v=130.0, wavelength=0.15, e=3e-3, m=[900.0, 2500.0, 6000.0], k=[5e6, 400e3], extrapolation=0),
]

DYNAMIC = [
    dict(v=60.0, wavelength=1.0, e=0.35e-3),
    dict(v=120.0, wavelength=0.2, e=1e-3),  # loses contact
    dict(v=280.0, wavelength=0.5, e=2e-3),  # another pole count: the padding
    dict(v=90.0, wavelength=0.1, e=0.5e-3, contact="linear"),
    dict(v=100.0, wavelength=1.0, e=0.35e-3, initial="static", gravity="each"),  # preloaded track
    dict(v=150.0, wavelength=0.3, e=1.5e-3, max_iterations=2),  # fails
    dict(v=200.0, wavelength=0.5, e=2e-3, K0=6e6, c_vehicle=[10e3, 5e3], k_c=1e9, contact="linear"),
]


@pytest.mark.parametrize("base, tend, rows", [
    ("paper-fig8c", 0.12, QUASI_STATIC), ("paper-fig8c-dynamic", 0.1, DYNAMIC),
], ids=["quasi-static", "dynamic"])
def test_mixed_batch_equals_direct(base, tend, rows):
    scenarios = mixed(base, tend, rows)
    assert len({batch_key(s.to_dict()) for s in scenarios}) == 1
    outcomes = run_batch(scenarios, series=range(len(scenarios)))
    refs = [assert_equal_case(s, o) for s, o in zip(scenarios, outcomes)]
    statuses = [o.status for o in outcomes]
    assert "error" in statuses and "ok" in statuses
    losses = [r["contact_loss_s"] for r in refs if isinstance(r, dict)]
    assert any(x > 0 for x in losses) and any(x == 0 for x in losses)  # contact loss in some cases only
    if base == "paper-fig8c":
        assert "warning" in statuses


def test_held_force_and_other_updates_equal_direct():
    """Hold.END (rigid contact on the dynamic track), and the Aitken and relaxation updates."""
    held = mixed("paper-fig8c-dynamic", 0.05, [
        dict(contact="permanent", track_hold="end", v=80.0), dict(track_hold="end", v=100.0, wavelength=0.2, e=1e-3),
    ])
    aitken = mixed("paper-fig8c", 0.05, [dict(update="aitken", v=80.0), dict(update="aitken", omega=0.05, v=120.0)])
    relax = mixed("paper-fig8c", 0.01, [dict(update="relaxation", omega=0.02, on_nonconvergence="warn", v=100.0),
                                        dict(update="relaxation", omega=0.01, on_nonconvergence="warn", k_c=2e7,
                                             contact="linear")])
    for group in (held, aitken, relax):
        for s, o in zip(group, run_batch(group, series=[0, 1])):
            assert_equal_case(s, o)


def test_a_batch_of_one_is_a_run():
    s = wheelrail.builtin("paper-fig7c-dynamic").replace(tend=0.05)
    res = run_single(s)
    assert np.array_equal(res.P, run_scenario(s, backend="direct").result.P)
    with pytest.raises(ConvergenceError, match="did not converge at t ="):
        run_single(s.replace(max_iterations=1))


def test_metrics_without_series_and_failures_at_build():
    s = wheelrail.builtin("paper-fig8c").replace(tend=0.02)
    bad = s.replace(ordering="jacobi", update="iqn-ils")
    out = run_batch([s, bad, s.replace(v=50.0)])
    assert [o.status for o in out] == ["ok", "error", "ok"]
    assert out[0].result is None and out[0].metrics["steps"] == 250
    assert "`ordering`" in out[1].message and "\n" not in out[1].message


def test_several_wheels_are_refused_naming_the_key():
    s = wheelrail.builtin("two-wheel-fig8c").replace(tend=0.01)
    (out,) = run_batch([s])
    assert out.status == "error" and isinstance(out.error, ScenarioError) and out.error.key == "vehicle_file"
    assert "`vehicle_file`" in out.message and "one wheel" in out.message and "\n" not in out.message


def test_device_gpu_without_cupy_is_a_one_line_error():
    from wheelrail.cosim.batch.device import gpu_available

    if gpu_available():
        pytest.skip("a GPU is available here (tests/test_batch_gpu.py covers it)")
    with pytest.raises(ScenarioError, match="--device gpu") as info:
        run_batch([wheelrail.builtin("paper-fig8c").replace(tend=0.01)], device="gpu")
    assert "\n" not in str(info.value) and info.value.key == "device"


def test_default_batch_size_follows_memory_and_workers():
    assert default_batch_size(10, workers=2) == 5  # one batch per worker
    assert default_batch_size(3000, workers=2) == 1000  # not smaller: the per-step overhead
    assert default_batch_size(10_000, workers=2) == 2500  # two batches per worker
    assert default_batch_size(10**7, workers=1) == 5000  # the cost per case-step stops falling
    assert 1 <= default_batch_size(10**7, workers=1, n_dofs=200) < 5000  # big vehicles: memory decides


def test_batch_key_and_w_static_agree_with_the_scenario():
    from wheelrail.model.batch import Builder

    s = wheelrail.builtin("paper-fig8c-dynamic").replace(v=120.0)
    assert batch_key(s) == batch_key(s.to_dict())
    assert Builder().build(0, s).w_static == s.w_static


# -- the vectorised updates against the scalar ones ------------------------------------------
def _maps(rng, B):
    """Non-increasing interface maps F_i(x) = max(0, a_i - b_i x) (a Hertz loop that can lose
    contact) or a - b x (bilateral), loop gains b up to ~100."""
    a, b = rng.uniform(1e4, 2e5, B), 10 ** rng.uniform(-1, 2, B)
    unilateral = rng.random(B) < 0.5
    return lambda i, x: max(0.0, a[i] - b[i] * x) if unilateral[i] else a[i] - b[i] * x


@pytest.mark.parametrize("kind", ["iqn-ils", "aitken"])
def test_batch_updates_follow_the_scalar_ones(kind):
    rng = np.random.default_rng(3)
    B, steps = 40, 30
    F = _maps(rng, B)
    omega, reuse = rng.uniform(0.005, 0.5, B), rng.integers(0, 3, B)
    use = rng.random(B) < 0.7
    if kind == "iqn-ils":
        scalar = [IQNILS(reuse=int(r), omega0=float(o)) for r, o in zip(reuse, omega)]
        batch = BatchIQNILS(B, omega, reuse)
    else:
        scalar = [Aitken(omega0=float(o)) for o in omega]
        batch = BatchAitken(B, omega)
    scalar = [Bracketed(u) if ok else u for u, ok in zip(scalar, use)]
    batch = BatchBracketed(batch, use)
    x = rng.uniform(0, 1e5, B)
    for _ in range(steps):
        for u in scalar:
            u.begin_step()
        batch.begin_step(slice(None))
        active = np.arange(B)
        xs = x.copy()
        for _ in range(int(rng.integers(1, 8))):  # a few iterations on a shrinking set of cases
            xt = np.array([F(i, xs[i]) for i in active])
            with np.errstate(all="ignore"):  # as in the engine: lanes not taken may divide by 0
                got = batch.update(active, xs[active], xt)
            want = np.array([scalar[i].update(np.array([xs[i]]), np.array([xt[j]]))[0] for j, i in enumerate(active)])
            np.testing.assert_array_equal(got, want)
            xs[active] = got
            active = active[rng.random(active.size) < 0.8]
            if not active.size:
                break
        x = xs * rng.uniform(0.9, 1.1, B)


def test_every_irregularity_kind_equals_direct(tmp_path):
    """Corrugation, a measured profile, a random profile alone and summed with the
    corrugation, a wheel flat: the rail's z per case, and the wheel's own."""
    profile = tmp_path / "p.csv"
    x = np.linspace(0.0, 30.0, 301)
    profile.write_text("x, z\n" + "\n".join(f"{a}, {-1e-4 * np.sin(3.1 * a) ** 2}" for a in x))
    psd = dict(psd="fra-4", seed=3, lambda_min=1.0, lambda_max=30.0)
    group = mixed("paper-fig8c-dynamic", 0.05, [
        dict(v=100.0), dict(irregularity="profile", profile_file=str(profile), v=90.0),
        dict(irregularity="psd", v=150.0, **psd), dict(irregularity="corrugation", v=120.0, **psd),
        dict(irregularity="none", flat_length=[0.06], flat_x0=[1.0], wheel_radius=0.46, v=60.0),
    ])  # speeds of the other dynamic batches: their fits are made once
    for s, o in zip(group, run_batch(group, series=range(len(group)))):
        assert_equal_case(s, o)
        assert np.abs(o.result.z).max() > 0
