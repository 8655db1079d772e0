"""Figures of the paper report (matplotlib, Agg backend), each written as PNG and SVG.

The paper's axes: normalised deflection w_bar = w / w_static against t [s] (w_static =
P0 I(v)/2pi for Figs. 7-8, m1 g I/2pi for Fig. 5), panels (a) permanent contact, (b) Hertz
contact, (c) Hertz contact over the corrugation.
"""
from __future__ import annotations

import io
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..atomic import atomic_write_bytes
from .cases import Series

#: At most this many points per plotted line (the SVG stays small; 0.6 s / 3000 = 0.2 ms
#: still resolves the 184 Hz Hertz-contact mode with ~27 points per period).
MAX_POINTS = 3000
PANEL_TITLES = {
    "a": "(a) no loss of contact (permanent)",
    "b": "(b) Hertzian contact",
    "c": "(c) Hertzian contact, rail-head corrugation (Eq. 18)",
}
TRACK_LABEL = {"quasi-static": "quasi-static track (Eq. 5)", "dynamic": "dynamic track (moving Green's function)"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "wheelrail-report"  # reproducible SVG ids
    return plt


def _thin(t: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
    k = max(1, int(np.ceil(t.size / MAX_POINTS)))
    return (t[::k],) + tuple(y[::k] for y in ys)


def save(fig, out_dir: Path, stem: str) -> list[Path]:  # noqa: ANN001
    """Write ``stem``.png and ``stem``.svg into out_dir; close the figure."""
    plt = _plt()
    paths = []
    for fmt, meta in (("png", {"Software": None}), ("svg", {"Date": None, "Creator": None})):
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=130, metadata=meta)
        path = out_dir / f"{stem}.{fmt}"
        atomic_write_bytes(path, buf.getvalue())
        paths.append(path)
    plt.close(fig)
    return paths


def fig5(dynamic: Series, quasi: Series, ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None):
    """Fig. 5: w0_bar and w1_bar of the mass-spring oscillator, both tracks and the reference."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 5))
    for s, ls, lab in ((dynamic, "-", "dynamic track"), (quasi, "--", "quasi-static track")):
        t, w0, w1 = _thin(s.t, s.w0 / s.w_static, s.w[0] / s.w_static)
        ax.plot(t, w0, ls, color="C0", lw=1.1, label=rf"$\bar w_0$, {lab}")
        ax.plot(t, w1, ls, color="C1", lw=1.1, label=rf"$\bar w_1$, {lab}")
    if ref is not None:
        t, w0, w1 = _thin(*ref)
        ax.plot(t, w0, ":", color="k", lw=1.4, label=r"$\bar w_0$, finite-beam reference")
        ax.plot(t, w1, "-.", color="k", lw=0.9, label=r"$\bar w_1$, finite-beam reference")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"normalised deflection $\bar w = w\,/\,(m_1 g I/2\pi)$")
    ax.set_title("Fig. 5: mass-spring oscillator on the rail ($G_P$ = 0), v = 100 m/s", fontsize=10)
    ax.set_xlim(0.0, float(dynamic.t[-1]))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    fig.tight_layout()
    return fig


def fig78(figure: str, track_model: str, panels: Mapping[str, Series]):
    """Fig. 7 (undamped) or 8 (damped): panels (a)(b)(c) of w0_bar..w3_bar against t."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    damping = "undamped" if figure == "7" else "damped"
    for ax, panel in zip(axes, "abc"):
        s = panels[panel]
        ws = s.w_static
        t, w0, *ws_ = _thin(s.t, s.w0 / ws, *(wi / ws for wi in s.w))
        ax.plot(t, w0, color="k", lw=1.2, label=r"$\bar w_0$ (rail)")
        for i, wi in enumerate(ws_, start=1):
            ax.plot(t, wi, lw=0.9, label=rf"$\bar w_{i}$ ($m_{i}$)")
        if s.scenario.irregularity.kind != "none":
            irr, v = s.scenario.irregularity, s.scenario.track.v
            ax.axvspan(irr.x_z1 / v, irr.x_z2 / v, color="0.9", zorder=0)
        ax.set_title(PANEL_TITLES[panel], fontsize=9, loc="left")
        ax.set_ylabel(r"$\bar w = w\,/\,(P_0 I/2\pi)$")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[-1].set_xlim(0.0, float(panels["a"].t[-1]))
    fig.suptitle(f"Fig. {figure}: {damping} oscillator, v = 100 m/s, {TRACK_LABEL[track_model]}", fontsize=10)
    fig.tight_layout()
    return fig


def contact_force(series: Mapping[tuple[str, str, str], Series]):
    """P/P0 of panels (b) and (c), rows undamped/damped, columns the track models.
    ``series`` maps (damping, track_model, panel) to a run."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True, sharey=True)
    for i, damping in enumerate(("undamped", "damped")):
        for j, track in enumerate(("quasi-static", "dynamic")):
            ax = axes[i, j]
            for panel, color, lab in (("b", "0.55", "(b) smooth rail"), ("c", "C3", "(c) corrugation")):
                s = series[(damping, track, panel)]
                t, p = _thin(s.t, s.P / s.P0)
                ax.plot(t, p, color=color, lw=0.8, label=lab)
            sc = series[(damping, track, "c")].scenario
            ax.axvspan(sc.irregularity.x_z1 / sc.track.v, sc.irregularity.x_z2 / sc.track.v, color="0.92", zorder=0)
            ax.axhline(0.0, color="k", lw=0.6)
            ax.set_title(f"{damping}, {track} track", fontsize=9)
            ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel(r"$P/P_0$")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Contact force; shaded: the corrugation (contact is lost where P <= 0)", fontsize=10)
    fig.tight_layout()
    return fig


def study_sweep(rows: Sequence[Mapping], dimension: str, xlabel: str, scale: float = 1.0, logx: bool = True):
    """min and max of P/P0 on the corrugation against one study dimension."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for track, marker in (("quasi-static", "o"), ("dynamic", "s")):
        for damping, ls in (("undamped", "-"), ("damped", "--")):
            pts = sorted((r["value"] * scale, r["P_min_over_P0"], r["P_max_over_P0"]) for r in rows
                         if r["dimension"] == dimension and r["track_model"] == track
                         and r["damping"] == damping and r.get("status") == "ok")
            if not pts:
                continue
            x, pmin, pmax = map(np.array, zip(*pts))
            lab = f"{track}, {damping}"
            a1.plot(x, pmin, ls, marker=marker, ms=4, label=lab)
            a2.plot(x, pmax, ls, marker=marker, ms=4, label=lab)
    for ax, lab in ((a1, r"min $P/P_0$ on the corrugation"), (a2, r"max $P/P_0$ on the corrugation")):
        if logx:
            ax.set_xscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3, which="both")
    a1.axhline(0.0, color="k", lw=0.8)
    a1.legend(fontsize=7)
    fig.tight_layout()
    return fig


def study_transfer(curves: Mapping[tuple[str, str], np.ndarray], f_hz: np.ndarray, marks_hz: Sequence[float]):
    """(e/2)|T(f)|/P0: the linear dynamic-force amplitude per P0 of the paper's corrugation
    depth against its frequency v/wavelength; 1 means the harmonic alone unloads the wheel."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for (track, damping), y in curves.items():
        ax.loglog(f_hz, y, "-" if damping == "damped" else ":", label=f"{track}, {damping}")
    ax.axhline(1.0, color="k", lw=0.8)
    for f in marks_hz:
        ax.axvline(f, color="0.7", lw=0.6)
    ax.set_xlabel(r"excitation frequency $v/\lambda$ [Hz] (grey: the study's wavelengths)")
    ax.set_ylabel(r"$(e/2)\,|T|\,/\,P_0$, e = 0.35 mm")
    ax.set_title("Linearised contact-force amplitude per unit static load", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
