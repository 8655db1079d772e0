"""paper-reproduction.md, rendered from the claims (the content of claims.json).

Rows of the main table carry ids (C1, C2, ...) so that tools and tests can find them.
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

TRACKS = ("quasi-static", "dynamic")
DAMPINGS = ("undamped", "damped")
FIG = {"undamped": "7", "damped": "8"}
#: A number "agrees" with the paper's if within this relative distance (the paper's
#: figures give about two significant digits).
AGREE_REL = 0.25

FIGURES = [
    ("fig5", "Fig. 5: mass-spring oscillator, dynamic and quasi-static track against the finite-beam reference"),
    ("fig7-quasi-static", "Fig. 7a-c (undamped), quasi-static track (the paper's Eq. 5)"),
    ("fig8-quasi-static", "Fig. 8a-c (damped), quasi-static track"),
    ("fig7-dynamic", "Fig. 7a-c (undamped), dynamic track"),
    ("fig8-dynamic", "Fig. 8a-c (damped), dynamic track"),
    ("contact-force", "Contact force P/P0 of panels (b) and (c)"),
    ("study-wavelength", "Parameter study: corrugation wavelength"),
    ("study-depth", "Parameter study: corrugation depth"),
    ("study-transfer", "Linearised contact-force amplitude against the excitation frequency"),
]


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{x:+.1f} %"


def _verdict(ok: bool) -> str:
    return "agrees" if ok else "**differs**"


def _close(ours: float | None, paper: float) -> bool:
    return ours is not None and abs(ours - paper) <= AGREE_REL * abs(paper)


def _loss_cell(c: Mapping[str, Any]) -> str:
    if c["corrugation_contact_loss"]:
        return f"yes, first at t = {c['corrugation_first_loss_t']:.4f} s (agrees)"
    return f"no: min P/P0 = {c['P_min_over_P0']:.3f} on W (**differs**)"


def _row(rid: str, claim: str, paper: str, cells: Sequence[str], how: str) -> str:
    return f"| {rid} | {claim} | {paper} | {cells[0]} | {cells[1]} | {how} |"


def main_rows(cl: Mapping[str, Any]) -> list[str]:
    """The table of the paper's statements beside ours (ids C1-C13)."""
    rows, n = [], 0

    def add(claim: str, paper: str, cells: Sequence[str], how: str) -> None:
        nonlocal n
        n += 1
        rows.append(_row(f"C{n}", claim, paper, cells, how))

    for d in DAMPINGS:
        f = FIG[d]
        add(f"Hertz vs permanent contact, amplitude of w0 (Fig. {f}b vs {f}a, {d})", "up to +8 %",
            [f"{_pct(cl[t][d]['hertz_vs_permanent_pct'])} ({_verdict(_close(cl[t][d]['hertz_vs_permanent_pct'], 8.0))})"
             for t in TRACKS], "peak ratio, 0-0.6 s")
    for d in DAMPINGS:
        f = FIG[d]
        add(f"Contact lost when the wheel meets the corrugation (Fig. {f}c, {d})", "yes, at t = 0.2 s",
            [_loss_cell(cl[t][d]) for t in TRACKS], "P <= 0 in W = [0.2, 0.4] s")
    for d in DAMPINGS:
        f = FIG[d]
        add(f"Total duration of the contact loss (Fig. {f}c, {d})", "not stated (visible in the figure)",
            [f"{cl[t][d]['corrugation_contact_loss_s']:.4f} s" for t in TRACKS], "points with P <= 0 in W x step")
    for d, paper in (("undamped", 85.0), ("damped", 57.0)):
        f = FIG[d]
        add(f"Rise of the rail deflection caused by the corrugation (Fig. {f}c vs {f}b, {d})", f"+{paper:.0f} %",
            [f"{_pct(cl[t][d]['corrugation_rise_pct'])} ({_verdict(_close(cl[t][d]['corrugation_rise_pct'], paper))})"
             for t in TRACKS], "max_W w0 (c) / max_W w0 (b) - 1")
    for d in DAMPINGS:
        f = FIG[d]
        add(f"Largest contact force on the corrugation (Fig. {f}c, {d})", "\"high impact loads\" (no number)",
            [f"P_max/P0 = {cl[t][d]['P_max_over_P0']:.3f}" for t in TRACKS], "max_W P / P0")
    cells = []
    for t in TRACKS:
        a = cl[t]["damped"]["approach_to_one"]
        ok = all(abs(a[p]["mean"] - 1.0) <= 0.05 for p in "ab")
        cells.append("; ".join(f"8{p}: mean {a[p]['mean']:.3f}, max dev {a[p]['max_dev']:.3f}" for p in "ab")
                     + f" ({_verdict(ok)})")
    add("Damping brings w0_bar close to 1 (Fig. 8a, 8b)", "yes", cells, "w0_bar on [0.5, 0.6] s")
    f5 = cl["fig5"]
    cells = []
    for t in TRACKS:
        g = f5[t]
        if "w0_max_abs_diff" in g:
            ok = max(g["w0_max_abs_diff"], g["w1_max_abs_diff"]) <= 0.02
            cells.append(f"max abs diff w0_bar {g['w0_max_abs_diff']:.4f}, w1_bar {g['w1_max_abs_diff']:.4f} "
                         f"({_verdict(ok)})")
        else:
            cells.append("reference not available")
    add("Fig. 5 validation: agreement with an independent solution", "agrees with Dimitrovová's analytical solution",
        cells, "vs the finite-beam reference, 0-0.6 s")
    tm = cl["fig7c_timing"]
    add("Run time of Fig. 7c", "~40 s (quad-core i5, 3.4 GHz)",
        [f"{tm[t]['fmu_total_s']:.1f} s through the FMUs ({tm[t]['direct_s']:.1f} s in-process), {tm[t]['steps']} steps"
         for t in TRACKS], "wall time, FMUs prebuilt")
    return rows


def _other_rows(cl: Mapping[str, Any]) -> list[str]:
    out = ["| Quantity | " + " | ".join(f"{t}, {d}" for t in TRACKS for d in DAMPINGS) + " |",
           "|---|" + "---|" * 4]
    keys = [
        ("Hertz vs permanent, peak-to-peak on [0.1, 0.6] s", "hertz_vs_permanent_p2p_pct", _pct),
        ("Hertz vs permanent, largest pointwise difference / w_static", "hertz_vs_permanent_pointwise_pct", _pct),
        ("max w0_bar, permanent (a)", "w0_bar_max_permanent", lambda x: f"{x:.4f}"),
        ("max w0_bar, Hertz (b)", "w0_bar_max_hertz", lambda x: f"{x:.4f}"),
        ("rise over the static deflection, max_W w0_bar (c) - 1", "corrugation_rise_over_static_pct", _pct),
        ("largest pointwise increase (c) - (b) on W / w_static", "corrugation_increment_pct", _pct),
        ("max_W w0_bar (c)", "w0_bar_max_corrugation", lambda x: f"{x:.4f}"),
        ("max_W w0_bar (b)", "w0_bar_max_smooth", lambda x: f"{x:.4f}"),
        ("min_W P/P0 (c)", "P_min_over_P0", lambda x: f"{x:.4f}"),
        ("min P/P0 on [0.05, 0.2) s (c): margin before the corrugation", "P_min_before_over_P0", lambda x: f"{x:.4f}"),
        ("contact loss over the whole run (c)", "contact_loss_run_s", lambda x: f"{x:.4f} s"),
    ]
    for label, key, fmt in keys:
        out.append(f"| {label} | " + " | ".join(fmt(cl[t][d][key]) for t in TRACKS for d in DAMPINGS) + " |")
    return out


def _cell(r: Mapping[str, Any]) -> str:
    if r.get("status") != "ok":
        return f"failed: {r.get('message', '')[:60]}"
    head = f"**lost {r['contact_loss_s']:.4f} s**" if r["contact_loss"] else "kept"
    return f"{head}; P/P0 {r['P_min_over_P0']:.2f}-{r['P_max_over_P0']:.2f}; rise {_pct(r['rise_pct'])}"


def study_table(rows: Sequence[Mapping[str, Any]], dimension: str, label: str, fmt) -> list[str]:  # noqa: ANN001
    """One row per value of ``dimension``, one column per track model and damping."""
    values = []
    for r in rows:
        if r["dimension"] == dimension and r["value"] not in values:
            values.append(r["value"])
    by = {(r["value"], r["track_model"], r["damping"]): r for r in rows if r["dimension"] == dimension}
    out = [f"| {label} | " + " | ".join(f"{t}, {d}" for t in TRACKS for d in DAMPINGS) + " |", "|---|" + "---|" * 4]
    for v in values:
        out.append(f"| {fmt(v)} | " + " | ".join(_cell(by[(v, t, d)]) for t in TRACKS for d in DAMPINGS) + " |")
    return out


def _critical(cl: Mapping[str, Any]) -> list[str]:
    est = {(e["track_model"], e["damping"]): e for e in cl["linear_analysis"]["estimate"] if e["wavelength_m"] == 1.0}
    out = ["| Track model | Damping | simulated: smallest depth losing contact (bisection bracket) "
           "| linear harmonic estimate e_harm = 2 P0 / abs(T) |",
           "|---|---|---|---|"]
    for c in cl["parameter_study"]["critical_depth"]:
        lo, hi = c["e_lo_mm"], c["e_hi_mm"]
        if hi is None:
            deepest = max(r["value"] for r in cl["parameter_study"]["rows"] if r["dimension"] == "depth")
            sim = f"none up to {deepest * 1e3:.1f} mm"
        elif lo is None:
            sim = f"<= {hi:.2f} mm"
        else:
            sim = f"between {lo:.2f} and {hi:.2f} mm"
        e = est.get((c["track_model"], c["damping"]))
        out.append(f"| {c['track_model']} | {c['damping']} | {sim} | {e['e_harm_mm']:.2f} mm |" if e else
                   f"| {c['track_model']} | {c['damping']} | {sim} | n/a |")
    return out


def _linear_table(cl: Mapping[str, Any]) -> list[str]:
    est = {(e["track_model"], e["damping"], e["wavelength_m"]): e for e in cl["linear_analysis"]["estimate"]}
    lams = sorted({e["wavelength_m"] for e in cl["linear_analysis"]["estimate"]}, reverse=True)
    out = ["| wavelength [m] | v/wavelength [Hz] | dynamic abs(alpha)/alpha0, phase | abs(T) quasi-static [N/m] "
           "| abs(T) dynamic [N/m] | (e/2) abs(T)/P0 quasi-static | (e/2) abs(T)/P0 dynamic | e_harm quasi-static "
           "| e_harm dynamic |",
           "|---|---|---|---|---|---|---|---|---|"]
    for lam in lams:
        q, d = est[("quasi-static", "damped", lam)], est[("dynamic", "damped", lam)]
        out.append(f"| {lam:g} | {q['frequency_hz']:.1f} | "
                   f"{d['alpha_r_over_alpha0']:.3f}, {d['alpha_r_phase_deg']:.0f} deg | "
                   f"{q['T_N_per_m']:.3g} | {d['T_N_per_m']:.3g} | {q['dP_over_P0']:.3f} | {d['dP_over_P0']:.3f} | "
                   f"{q['e_harm_mm']:.2f} mm | {d['e_harm_mm']:.2f} mm |")
    return out


def _reproducing(cl: Mapping[str, Any]) -> list[str]:
    rep = cl["parameter_study"]["reproduces_contact_loss"]
    if not rep:
        return ["No variant of the study loses contact with both the undamped and the damped oscillator."]
    out = ["| Track model | Variant | loss undamped / damped [s] | rise undamped / damped (paper +85 / +57 %) "
           "| rise over static undamped / damped |",
           "|---|---|---|---|---|"]
    for r in rep:
        v = r["value"]
        val = (f"{v * 1e3:g} mm" if r["dimension"] == "depth"
               else (f"{v:g} m" if r["dimension"] == "wavelength" else str(v)))
        out.append(f"| {r['track_model']} | {r['dimension']} = {val} | {r['contact_loss_s']['undamped']:.4f} / "
                   f"{r['contact_loss_s']['damped']:.4f} | "
                   f"{_pct(r['rise_pct']['undamped'])} / {_pct(r['rise_pct']['damped'])} | "
                   f"{_pct(r['rise_over_static_pct']['undamped'])} / {_pct(r['rise_over_static_pct']['damped'])} |")
    return out


def render(cl: Mapping[str, Any]) -> str:
    """The whole document."""
    from .text import discussion, header, reproduce

    rows = cl["parameter_study"]["rows"]
    parts: list[str] = header(cl)
    parts += ["## The paper's statements beside ours", "",
              "| # | Statement (figure) | Paper | Quasi-static track | Dynamic track | Measured as |",
              "|---|---|---|---|---|---|", *main_rows(cl), "",
              "W is the corrugation window [x_z1/v, x_z2/v] = [0.2, 0.4] s. \"agrees\" means: within "
              f"{AGREE_REL:.0%} of the paper's number (C1, C2, C7, C8), the same yes/no (C3, C4), a mean w0_bar "
              "within 0.05 of 1 (C11), w_bar within 0.02 of the reference (C12). Every definition is in the next "
              "section.", ""]
    parts += ["## Definitions", ""] + [f"* `{k}`: {v}" for k, v in cl["definitions"].items()] + [""]
    parts += ["## Other readings of the same statements", "", *_other_rows(cl), ""]
    parts += discussion(cl)
    parts += ["## Parameter study", "",
              "Each variant changes one thing of Fig. 7c (undamped) / Fig. 8c (damped); cells: contact kept or "
              "lost (duration on W), the range of P/P0 on W, and the rise (max_W w0 over the smooth-rail run's "
              "max_W w0, minus 1). Every wavelength fits a whole number of times into the 20 m corrugation (the "
              "resonance wavelengths of `wheelrail.report.linear.resonance` are rounded to 20/n m): Eq. 18 is cut off "
              "at x_z1 and x_z2, not tapered, so another wavelength would make z jump there, and on the dynamic "
              "track, which has no instantaneous compliance (h(0) = 0), a jump of the rail surface is taken up by the "
              "Hertz spring alone and unloads the wheel by itself. The study runs with max_iterations = "
              f"{cl['parameter_study']['max_iterations']} and resolves each corrugation period with at least "
              f"{cl['parameter_study']['points_per_period']} steps.", "",
              "### Corrugation wavelength (e = 0.35 mm)", "",
              *study_table(rows, "wavelength", "wavelength [m] (v/wavelength)",
                           lambda v: f"{v:g} ({100.0 / v:.0f} Hz)"), "",
              "### Corrugation depth (wavelength 1 m)", "",
              *study_table(rows, "depth", "depth e [mm]", lambda v: f"{v * 1e3:g}"), "",
              "### Sign of z, gravity convention, initial state (e = 0.35 mm, wavelength 1 m)", "",
              *study_table(rows, "sign", "sign of z",
                           lambda v: {"flipped": "flipped (a dip, z >= 0)",
                                      "printed-profile": "as printed, via a sampled profile (check)"}[v]),
              *study_table(rows, "gravity", "gravity", lambda v: f"{v} (each mass its own weight)")[2:],
              *study_table(rows, "initial", "initial state", lambda v: f"{v} (static equilibrium)")[2:], "",
              "### Smallest depth that loses contact (wavelength 1 m)", "", *_critical(cl), "",
              "### Linearised force response (damped vehicle, contact linearised at P0)", "", *_linear_table(cl), "",
              "### Variants that lose contact with both oscillators", "", *_reproducing(cl), ""]
    parts += ["## Figures", ""] + [f"![{cap}]({stem}.png)\n\n*{cap}* ([SVG]({stem}.svg))\n" for stem, cap in FIGURES]
    parts += reproduce(cl)
    return "\n".join(parts) + "\n"
