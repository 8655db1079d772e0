"""Gauges on the rail: the deflection and bending moment at fixed track positions (scenario
key ``x_obs``) as the vehicle passes, computed after a run from its contact-force history
through the rail's Green's function (:func:`track_model.observation.observe`) on the dynamic
track, through the steady deflection and moment lines alpha(0; v, xi) on the quasi-static one
(the same model as its contacts: Eq. 5 at every offset).  On the discrete track the run's
response is replayed from the force history (the same steps, :func:`discrete_gauges`), which
also gives the force through the pad of the sleeper nearest each gauge.

The dynamic track's modes are stepped by the compiled loop (:mod:`wheelrail.io.ring_recurrence`),
numpy's where no C compiler is at hand.

Track.fmu does not output them: the fixed-frame response takes ~5000 wavenumber modes per
load (the moving-frame realisation the FMU steps covers the contacts only), about 100 times a
step's cost, while after the run it is one vectorised pass over the history.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from threadpoolctl import threadpool_limits

from track_model.observation import RingGrid, observe
from track_model.offset_receptance import deflection_line, moment_line

from ..cosim.master import SimulationResult
from ..model.assemble import discrete_response
from ..model.choices import Hold, InitialState, TrackModel
from ..model.scenario import Scenario
from .ring_recurrence import compiled_recurrence

#: Ring circumference [m] at least this many times the farthest contact-gauge distance
#: (the ring's images of the response stay 3/4 of it away; track_model.observation).
RING_MARGIN = 4.0


@dataclass(frozen=True)
class GaugeSeries:
    """w [m] and M [N.m], one row per gauge x_obs [m], one column per communication point;
    F_sleeper [N] the force through the pad of the nearest sleeper (the discrete track only)."""

    x_obs: tuple[float, ...]
    w: np.ndarray
    M: np.ndarray
    F_sleeper: np.ndarray | None = None


def gauges(scenario: Scenario, result: SimulationResult,
           progress: Callable[[int], None] | None = None) -> GaugeSeries | None:
    """The gauges' series of a run, or None without ``x_obs``; ``progress(n)`` after n more
    steps of the dynamic track's history."""
    if not scenario.run.x_obs:
        return None
    P = result.P.T  # n_points x n_contacts
    a = np.asarray(scenario.trailing)
    x = np.asarray(scenario.run.x_obs)
    if scenario.track.track_model == TrackModel.DISCRETE:
        return discrete_gauges(scenario, result)
    if scenario.track.track_model == TrackModel.QUASI_STATIC:
        # xi = x_obs - x_j(t): the gauge's position in contact j's moving frame
        xi = x[:, None, None] - (scenario.track.v * result.t[None, :, None] - a[None, None, :])
        p, v = scenario.track.params, scenario.track.v
        w = np.einsum("otj,jt->ot", deflection_line(p, v, xi), P.T)
        M = np.einsum("otj,jt->ot", moment_line(p, v, xi), P.T)
        return GaugeSeries(tuple(scenario.run.x_obs), w, M)
    span = float(np.abs(x[None, :, None] - (scenario.track.v * result.t[:, None, None] - a[None, None, :])).max())
    grid = RingGrid(length=max(RingGrid().length, RING_MARGIN * span * 1.01))
    with threadpool_limits(limits=1, user_api="blas"):  # thin products: BLAS threads only wait on each other
        obs = observe(scenario.track.params, scenario.track.speed, scenario.trailing, result.t, P, scenario.run.x_obs,
                      preload=scenario.run.initial == InitialState.STATIC, grid=grid, progress=progress,
                      recurrence=compiled_recurrence())
    return GaugeSeries(tuple(scenario.run.x_obs), obs.w.T.copy(), obs.M.T.copy())


def discrete_gauges(scenario: Scenario, result: SimulationResult) -> GaugeSeries:
    """The discrete track's gauges: its response (:func:`wheelrail.model.assemble.discrete_response`)
    stepped again through the run's contact forces, as the run stepped it (the track's hold), and
    :meth:`~track_model.discrete.moving.DiscreteMovingResponse.gauges` at each communication point."""
    response = discrete_response(scenario)
    P = result.P.T  # n_points x n_contacts
    end_hold = scenario.track.track_hold == Hold.END
    out = np.empty((3, len(scenario.run.x_obs), result.t.size))
    r = response.initial(P[0])
    with threadpool_limits(limits=1, user_api="blas"):
        for k in range(result.t.size):
            if k:
                r = response.advance(r, P[k] if end_hold else P[k - 1], P[k], float(result.t[k] - result.t[k - 1]))
            out[:, :, k] = response.gauges(r, scenario.run.x_obs)
    return GaugeSeries(tuple(scenario.run.x_obs), out[0], out[1], out[2])
