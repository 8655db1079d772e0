"""Heat maps of a sweep: any metric over two keys, e.g. a contact-loss map (contact_loss_s
over v and wavelength).  Cells are the distinct values of each key (a categorical axis, so
uneven grids stay readable); several rows in one cell (other keys varied) are reduced with
``agg``; a cell whose cases all failed is hatched.  Randomly sampled sweeps, whose values
rarely repeat, are drawn as a scatter coloured by the metric instead.
"""
from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..atomic import atomic_write_bytes
from ..errors import ScenarioError
from .store import METRIC_COLUMNS, read_results

UNITS = {
    "w0_bar_max": "-", "P_max": "N", "P_min": "N", "contact_loss_s": "s", "iterations_mean": "-",
    "iterations_max": "-", "steps": "-", "flagged_steps": "-", "wall_s": "s", "case_s": "s",
}
NUMERIC_METRICS = tuple(c.name for c in METRIC_COLUMNS if c.kind in ("float", "int"))
NONNEGATIVE = ("contact_loss_s", "flagged_steps")  # their colour scale starts at 0
AGGREGATES = {"max": np.nanmax, "min": np.nanmin, "mean": np.nanmean}
#: Above this many cells per row, a sweep is drawn as a scatter (random sampling).
SPARSE_CELLS_PER_ROW = 2
ANNOTATE_MAX_CELLS = 144  # beyond this the numbers no longer fit in the cells


@dataclass(frozen=True)
class HeatMap:
    x: str
    y: str
    metric: str
    agg: str
    x_values: tuple[Any, ...]
    y_values: tuple[Any, ...]
    values: np.ndarray  # (len(y_values), len(x_values)); NaN where no successful case
    failed: np.ndarray  # bool, same shape: cells with rows, all of them errors
    points: tuple[tuple[Any, Any, float], ...]  # successful (x, y, metric) per row
    merged: bool = False  # some cell holds several successful rows (reduced with agg)

    @property
    def sparse(self) -> bool:
        numeric = all(isinstance(v, (int, float)) for v in self.x_values + self.y_values)
        return numeric and self.values.size > SPARSE_CELLS_PER_ROW * max(1, len(self.points))


def _key_value(row: Mapping[str, Any], key: str) -> Any:
    value = row[key] if key in row else (row.get("scenario") or {}).get(key)
    return json.dumps(value) if isinstance(value, (list, dict)) else value


def _sort_key(v: Any) -> tuple[int, Any]:
    return (0, v) if isinstance(v, (int, float)) else (1, str(v))


def heatmap_data(
    rows: Sequence[Mapping[str, Any]], x: str, y: str, metric: str, agg: str = "max",
    param_keys: Sequence[str] = (),
) -> HeatMap:
    """Reduce rows to a grid of ``metric`` over the distinct values of ``x`` and ``y``."""
    if metric not in NUMERIC_METRICS:
        raise ScenarioError(f"--metric must be one of {', '.join(NUMERIC_METRICS)}, got {metric!r}")
    if agg not in AGGREGATES:
        raise ScenarioError(f"--agg must be one of {', '.join(AGGREGATES)}, got {agg!r}")
    if not rows:
        raise ScenarioError("the sweep has no results yet")
    for flag, key in (("--x", x), ("--y", y)):
        if key not in rows[0] and key not in (rows[0].get("scenario") or {}):
            keys = ", ".join(param_keys) or "none"
            raise ScenarioError(f"{flag} {key!r} is neither a swept key ({keys}) nor a scenario key")
    xs = tuple(sorted({_key_value(r, x) for r in rows}, key=_sort_key))
    ys = tuple(sorted({_key_value(r, y) for r in rows}, key=_sort_key))
    cells: dict[tuple[int, int], list[float]] = {}
    seen: set[tuple[int, int]] = set()
    points = []
    for r in rows:
        ij = (ys.index(_key_value(r, y)), xs.index(_key_value(r, x)))
        seen.add(ij)
        value = r.get(metric)
        if r.get("status") != "error" and value is not None and not math.isnan(float(value)):
            cells.setdefault(ij, []).append(float(value))
            points.append((_key_value(r, x), _key_value(r, y), float(value)))
    values = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros((len(ys), len(xs)), dtype=bool)
    for ij in seen:
        if ij in cells:
            values[ij] = AGGREGATES[agg](cells[ij])
        else:
            failed[ij] = True
    merged = any(len(v) > 1 for v in cells.values())
    return HeatMap(x, y, metric, agg, xs, ys, values, failed, tuple(points), merged)


def _label(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def heatmap_png(hm: HeatMap, title: str = "") -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    unit = UNITS.get(hm.metric, "-")
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    if hm.sparse:
        px, py, pv = (np.array(c, dtype=float) for c in zip(*hm.points)) if hm.points else ([], [], [])
        art = ax.scatter(px, py, c=pv, cmap="viridis", s=30)
        ax.set_xlabel(hm.x)
        ax.set_ylabel(hm.y)
    else:
        finite = hm.values[np.isfinite(hm.values)]
        vmin = vmax = None
        if hm.metric in NONNEGATIVE and finite.size and (finite >= 0).all():
            vmin, vmax = 0.0, max(float(finite.max()), 1e-3)  # all zero: no contact loss anywhere
        art = ax.imshow(
            np.ma.masked_invalid(hm.values), origin="lower", cmap="viridis", aspect="auto", vmin=vmin, vmax=vmax
        )
        for i, j in zip(*np.nonzero(hm.failed)):
            ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="xx", color="0.5", lw=0))
            ax.text(j, i, "error", ha="center", va="center", fontsize=8, color="0.3")
        if hm.values.size <= ANNOTATE_MAX_CELLS:
            mid = (finite.min() + finite.max()) / 2 if finite.size else 0.0
            for (i, j), v in np.ndenumerate(hm.values):
                if np.isfinite(v):
                    ax.text(j, i, f"{v:.4g}", ha="center", va="center", fontsize=8, color="w" if v < mid else "k")
        ax.set_xticks(range(len(hm.x_values)), [_label(v) for v in hm.x_values],
                      rotation=45 if len(hm.x_values) > 8 else 0)
        ax.set_yticks(range(len(hm.y_values)), [_label(v) for v in hm.y_values])
        ax.set_xlabel(hm.x)
        ax.set_ylabel(hm.y)
    fig.colorbar(art, ax=ax, label=f"{hm.metric} [{unit}]")
    kind = "contact-loss map" if hm.metric == "contact_loss_s" else hm.metric
    note = f" ({hm.agg} over the other keys)" if hm.merged else ""
    ax.set_title(f"{title}: {kind}{note}" if title else f"{kind}{note}", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    return buf.getvalue()


def parse_where(items: Sequence[str]) -> dict[str, Any]:
    """``KEY=VALUE`` filters: the value as a number where it reads as one, else as text."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ScenarioError(f"--where must be KEY=VALUE, got {item!r}")
        try:
            out[key] = float(text)
        except ValueError:
            out[key] = text
    return out


def _matches(value: Any, wanted: Any) -> bool:
    if isinstance(wanted, float) and isinstance(value, (int, float)) and not isinstance(value, bool):
        return math.isclose(float(value), wanted, rel_tol=1e-9, abs_tol=1e-300)
    return str(value) == str(wanted) or value == wanted


def select_rows(rows: Sequence[Mapping[str, Any]], where: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    """The rows whose keys have the values of ``where`` (floats to 1e-9 relative)."""
    kept = list(rows)
    for key, wanted in where.items():
        if rows and key not in rows[0] and key not in (rows[0].get("scenario") or {}):
            raise ScenarioError(f"--where {key!r} is neither a swept key nor a scenario key")
        values = {_key_value(r, key) for r in kept}
        kept = [r for r in kept if _matches(_key_value(r, key), wanted)]
        if not kept:
            shown = ", ".join(_label(v) for v in sorted(values, key=_sort_key)[:12])
            raise ScenarioError(f"--where {key}={_label(wanted)} matches no row; {key} takes {shown}")
    return kept


def plot_sweep(
    out_dir: str | Path, x: str, y: str, metric: str, out_file: str | Path | None = None, agg: str = "max",
    where: Mapping[str, Any] | None = None,
) -> Path:
    """Write the heat map of ``metric`` over ``x`` and ``y`` for the sweep in ``out_dir``
    (only the rows matching ``where``, e.g. {"e": 0.00035})."""
    d = Path(out_dir)
    rows, param_keys = read_results(d)
    if where:
        rows = select_rows(rows, where)
    hm = heatmap_data(rows, x, y, metric, agg, param_keys)
    path = Path(out_file) if out_file else d / f"{metric}_{x}_{y}.png"
    if path.suffix.lower() != ".png":
        raise ScenarioError(f"--out must name a .png file, got {str(path)!r}")
    title = d.name + "".join(f", {k} = {_label(v)}" for k, v in (where or {}).items())
    atomic_write_bytes(path, heatmap_png(hm, title))
    return path
