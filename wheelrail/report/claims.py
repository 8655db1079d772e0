"""The machine-readable claims of the report (claims.json), from the runs' series."""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .cases import DAMPING_FIGURE, TRACK_MODELS, Failure, Series, paper_key, require
from .metrics import LATE_T, MARGIN_T, SETTLE_T, approach_to_one, corrugation_effect, fig5_agreement, hertz_vs_permanent
from .study import STUDY_MAX_ITERATIONS, reproducing_variants

#: The paper's quantitative statements (Section 4 and the abstract).
PAPER = {
    "hertz_vs_permanent_pct": "up to +8",
    "corrugation_contact_loss": True,
    "corrugation_contact_loss_t": 0.2,
    "corrugation_rise_pct": {"undamped": 85.0, "damped": 57.0},
    "damped_w0_bar_approaches": 1.0,
    "fig7c_wall_s": 40.0,
    "fig7c_machine": "8 GB RAM, 3.40 GHz quad-core Intel i5",
}

DEFINITIONS = {
    "corrugation_window": ("W = [x_z1/v, x_z2/v] = [0.2, 0.4] s, the communication points while the wheel is on "
                           "the corrugation"),
    "hertz_vs_permanent_pct": ("100 (max_t w0[Hertz, Fig. 7b/8b] / max_t w0[permanent, Fig. 7a/8a] - 1), "
                               "t over the whole run 0-0.6 s"),
    "hertz_vs_permanent_p2p_pct": f"the same with the peak-to-peak amplitude (max - min of w0) on [{SETTLE_T}, 0.6] s",
    "hertz_vs_permanent_pointwise_pct": "100 max_t |w0[Hertz] - w0[permanent]| / w_static",
    "corrugation_contact_loss": "P <= 0 at a communication point in W (Fig. 7c/8c)",
    "corrugation_contact_loss_s": "number of communication points in W with P <= 0 times the step",
    "contact_loss_run_s": "the same over the whole run (t > 0)",
    "corrugation_rise_pct": ("100 (max_W w0[Fig. 7c/8c] / max_W w0[Fig. 7b/8b] - 1): reference peak = the same setup "
                             "on the smooth rail, same window"),
    "corrugation_rise_over_static_pct": ("100 (max_W w0_bar[Fig. 7c/8c] - 1): reference = the static deflection "
                                         "w_static"),
    "corrugation_increment_pct": "100 max_W (w0[7c/8c] - w0[7b/8b]) / w_static: the largest pointwise increase",
    "P_max_over_P0": "max_W P / P0 of Fig. 7c/8c",
    "P_min_over_P0": "min_W P / P0 of Fig. 7c/8c",
    "P_min_before_over_P0": f"min P / P0 on [{MARGIN_T}, 0.2) s: the contact margin before the corrugation",
    "approach_to_one": f"mean and largest |w0_bar - 1| on [{LATE_T}, 0.6] s",
    "w_static": "P0 I(v)/2pi = P0 alpha(0; v) (Figs. 7-8), m1 g I(v)/2pi (Fig. 5)",
    "fig7c_wall_s": ("wall time of run_scenario(paper-fig7c, backend='fmu') with the FMUs already built: "
                     "instantiation, initialisation, every coupled step, termination"),
    "study_max_iterations": (f"the parameter study runs with max_iterations = {STUDY_MAX_ITERATIONS} "
                             "(50 in the built-ins)"),
}


def _per_case(results: Mapping[str, Series | Failure], track: str, damping: str) -> dict[str, Any]:
    fig = DAMPING_FIGURE[damping]
    a, b, c = (require(results, paper_key(f"paper-fig{fig}{p}", track)) for p in "abc")
    hp = hertz_vs_permanent(a, b)
    ce = corrugation_effect(b, c)
    return {
        "hertz_vs_permanent_pct": hp["peak_pct"],
        "corrugation_contact_loss": ce["contact_loss"],
        "corrugation_contact_loss_s": ce["contact_loss_s"],
        "corrugation_rise_pct": ce["rise_pct"],
        "P_max_over_P0": ce["P_max_over_P0"],
        "hertz_vs_permanent_p2p_pct": hp["p2p_pct"],
        "hertz_vs_permanent_pointwise_pct": hp["pointwise_pct"],
        "w0_bar_max_permanent": hp["w0_bar_max_permanent"],
        "w0_bar_max_hertz": hp["w0_bar_max_hertz"],
        "corrugation_first_loss_t": ce["first_loss_t"],
        "contact_loss_run_s": ce["contact_loss_run_s"],
        "corrugation_rise_over_static_pct": ce["rise_over_static_pct"],
        "corrugation_increment_pct": ce["increment_pct"],
        "w0_bar_max_corrugation": ce["w0_bar_max"],
        "w0_bar_max_smooth": ce["w0_bar_max_smooth"],
        "P_min_over_P0": ce["P_min_over_P0"],
        "P_min_before_over_P0": ce["P_min_before_over_P0"],
        "approach_to_one": {p: approach_to_one(s) for p, s in zip("abc", (a, b, c))},
        "iterations_mean": {p: s.iterations_mean for p, s in zip("abc", (a, b, c))},
        "wall_s": {p: s.wall_s for p, s in zip("abc", (a, b, c))},
        "step_s": {p: s.scenario.run.step for p, s in zip("abc", (a, b, c))},
    }


def _fig5(results: Mapping[str, Series | Failure], ref) -> dict[str, Any]:  # noqa: ANN001
    out: dict[str, Any] = {"reference": "wheelrail/report/finite_beam.py (finite beam, modal superposition)"}
    for tm in TRACK_MODELS:
        s = require(results, paper_key("paper-fig5", tm))
        out[tm] = fig5_agreement(s, *ref) if ref is not None else {"w0_bar_max": float(np.max(s.w0)) / s.w_static}
    return out


def paper_claims(results: Mapping[str, Series | Failure], ref, study: Mapping[str, Any],  # noqa: ANN001
                 lin_data: Mapping[str, Any], timing: Mapping[str, Mapping[str, float]]) -> dict[str, Any]:
    """claims.json without settings and figures."""
    claims: dict[str, Any] = {tm: {d: _per_case(results, tm, d) for d in DAMPING_FIGURE} for tm in TRACK_MODELS}
    claims["fig7c_wall_s"] = timing["quasi-static"]["fmu_total_s"]
    claims["fig7c_timing"] = dict(timing)
    claims["fig5"] = _fig5(results, ref)
    claims["paper"] = PAPER
    claims["definitions"] = DEFINITIONS
    claims["linear_analysis"] = dict(lin_data)
    claims["parameter_study"] = {
        **study,
        "reproduces_contact_loss": reproducing_variants(study["rows"]),
    }
    return claims
