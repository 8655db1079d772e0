"""Monte Carlo statistics of a sweep (``wheelrail stats DIR``): per group of the other axes,
the distribution over the realisations (the ``seed`` axis, or every case of the group).

For each group: the number of cases that ran (errors are counted apart), mean, standard
deviation and the 1/5/50/95/99 % quantiles of the peak contact force P_max/P0 and of the
smallest force min P/P0 (linear interpolation between order statistics, numpy's default), and
the probability of loss of contact (a case loses contact when ``contact_loss_s`` > 0) with its
exact (Clopper-Pearson) 95 % confidence interval.  P0 is each case's own static load per wheel,
as its row records it (the ``P0`` column: as run, so a vehicle FMU's measured one).
``min P/P0`` covers the whole run: start Monte Carlo cases from static equilibrium
(``initial = "static"``), or a start from rest puts 0 into it.

Outputs in the sweep folder (atomically): ``stats.csv``, ``stats.md`` (the table) and
``exceedance.png`` (1 - empirical CDF of P_max/P0 per group, log scale).
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..atomic import atomic_write_bytes
from ..errors import ScenarioError
from .store import read_results

#: The realisation axis a group's cases are drawn over.
REALISATION_KEY = "seed"
QUANTILES = (1, 5, 50, 95, 99)
CONFIDENCE = 0.95
STATS_FILES = ("stats.csv", "stats.md", "exceedance.png")


@dataclass(frozen=True)
class GroupStats:
    """The statistics of one group (``group``: the values of the other axes)."""

    group: tuple[tuple[str, Any], ...]
    n: int  # cases that ran
    errors: int
    P_max: np.ndarray  # P_max / P0 of each case, sorted
    P_min: np.ndarray  # min P / P0 of each case, sorted
    losses: int

    def summary(self, values: np.ndarray) -> dict[str, float]:
        if values.size == 0:
            return {"mean": math.nan, "std": math.nan, **{f"q{q}": math.nan for q in QUANTILES}}
        std = float(np.std(values, ddof=1)) if values.size > 1 else math.nan
        qs = np.percentile(values, QUANTILES)
        return {"mean": float(np.mean(values)), "std": std, **{f"q{q}": float(v) for q, v in zip(QUANTILES, qs)}}

    @property
    def p_loss(self) -> tuple[float, float, float]:
        """(k/n, low, high): the probability of loss of contact and its Clopper-Pearson interval."""
        return (self.losses / self.n, *clopper_pearson(self.losses, self.n)) if self.n else (math.nan,) * 3


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The exact binomial confidence interval of k successes in n trials."""
    from scipy.stats import beta

    a = 1.0 - confidence
    low = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
    return low, high


def _p0(rows: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """The P0 column of rows that ran [N]: each case's static load per wheel, as run."""
    p0 = np.array([r.get("P0", math.nan) for r in rows], dtype=float)
    bad = ~(p0 > 0)
    if bad.any():
        cid = rows[int(np.argmax(bad))].get("case_id", "?")
        raise ScenarioError(
            f"case {cid}: its row has no static load P0 (a sweep folder of an earlier wheelrail); "
            "run the sweep again into a new --out folder to get its statistics")
    return p0


def group_stats(rows: Sequence[Mapping[str, Any]], param_keys: Sequence[str],
                by: Sequence[str] | None = None) -> list[GroupStats]:
    """The rows grouped by ``by`` (default: every parameter key but ``seed``), sorted by value."""
    keys = tuple(k for k in param_keys if k != REALISATION_KEY) if by is None else tuple(by)
    for key in keys:
        if key not in param_keys:
            raise ScenarioError(f"--by {key}: not a swept key of this sweep; swept: {', '.join(param_keys) or 'none'}")
    groups: dict[tuple, list[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple((k, row.get(k)) for k in keys), []).append(row)
    out = []

    def order(item: tuple) -> tuple:  # numbers by value, the rest by their text
        return tuple((0, v, "") if isinstance(v, (int, float)) else (1, 0, str(v)) for _, v in item[0])

    for group, members in sorted(groups.items(), key=order):
        ok = [r for r in members if r.get("status") in ("ok", "warning")]
        p0 = _p0(ok)
        pmax = np.sort(np.array([r["P_max"] for r in ok], dtype=float) / p0) if ok else np.zeros(0)
        pmin = np.sort(np.array([r["P_min"] for r in ok], dtype=float) / p0) if ok else np.zeros(0)
        losses = sum(1 for r in ok if (r.get("contact_loss_s") or 0.0) > 0.0)
        out.append(GroupStats(group, len(ok), len(members) - len(ok), pmax, pmin, losses))
    return out


def _label(group: tuple[tuple[str, Any], ...]) -> str:
    return ", ".join(f"{k} = {v}" for k, v in group) or "all cases"


def stats_table(stats: Sequence[GroupStats]) -> str:
    """The markdown table of docs and ``stats.md``."""
    head = ("| group | n | P_max/P0 mean ± std | P_max/P0 q50 / q95 / q99 | min P/P0 mean | min P/P0 q1 / q5 / q50 "
            "| P(loss of contact) [95 % CI] |")
    lines = [head, "|" + "---|" * 7]
    for g in stats:
        a, b = g.summary(g.P_max), g.summary(g.P_min)
        p, lo, hi = g.p_loss
        err = f" ({g.errors} errors)" if g.errors else ""
        lines.append(
            f"| {_label(g.group)} | {g.n}{err} | {a['mean']:.3f} ± {a['std']:.3f} | {a['q50']:.3f} / {a['q95']:.3f} / "
            f"{a['q99']:.3f} | {b['mean']:.3f} | {b['q1']:.3f} / {b['q5']:.3f} / {b['q50']:.3f} | "
            f"{p:.3f} [{lo:.3f}, {hi:.3f}] |")
    return "\n".join(lines) + "\n"


def stats_csv(stats: Sequence[GroupStats]) -> bytes:
    buf = io.StringIO()
    keys = [k for k, _ in stats[0].group] if stats else []
    fields = [*keys, "n", "errors", *(f"P_max_over_P0_{s}" for s in ("mean", "std", *(f"q{q}" for q in QUANTILES))),
              *(f"P_min_over_P0_{s}" for s in ("mean", "std", *(f"q{q}" for q in QUANTILES))),
              "losses", "p_loss", "p_loss_low", "p_loss_high"]
    w = csv.writer(buf)
    w.writerow(fields)
    for g in stats:
        a, b = g.summary(g.P_max), g.summary(g.P_min)
        w.writerow([*(v for _, v in g.group), g.n, g.errors, *a.values(), *b.values(), g.losses, *g.p_loss])
    return buf.getvalue().encode()


def exceedance_png(stats: Sequence[GroupStats], title: str) -> bytes:
    """1 - ECDF of P_max/P0 per group (the fraction of realisations above each level)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for g in stats:
        if g.n:
            exceed = 1.0 - np.arange(g.n) / g.n  # P(P_max >= x_(i))
            ax.step(g.P_max, exceed, where="post", label=_label(g.group))
    ax.set_yscale("log")
    ax.set_xlabel(r"$P_{max}/P_0$")
    ax.set_ylabel("fraction of realisations exceeding")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    return buf.getvalue()


def sweep_stats(out_dir: str | Path, by: Sequence[str] | None = None, plot: bool = True) -> list[GroupStats]:
    """Compute the statistics of the sweep in ``out_dir`` and write :data:`STATS_FILES` there."""
    d = Path(out_dir)
    rows, param_keys = read_results(d)
    if not rows:
        raise ScenarioError(f"{d}: the sweep has no results yet")
    stats = group_stats(rows, param_keys, by)
    atomic_write_bytes(d / "stats.csv", stats_csv(stats))
    atomic_write_bytes(d / "stats.md", stats_table(stats).encode())
    if plot:
        title = f"{d.name}: exceedance of the peak contact force"
        atomic_write_bytes(d / "exceedance.png", exceedance_png(stats, title))
    return stats
