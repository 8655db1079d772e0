"""Sweep files: a base scenario, scalar overrides, and a ``[grid]`` or ``[random]`` table.

A SWEEP.toml reads::

    scenario = "paper-fig8c"      # a built-in name or a scenario TOML path (relative to this file)
    tend = 0.3                    # scalar overrides: any scenario key, applied to every case
    [grid]                        # Cartesian product over the lists (first key varies slowest)
    v = [60.0, 100.0]
    wavelength = [1.0, 0.1]

or, instead of ``[grid]``::

    [random]
    samples = 100                 # number of draws
    seed = 1                      # the draws depend only on (seed, key, sample index)
    # seed = {count = 50}         # instead: run every draw for the realisation seeds 0..49 of a
    #                             # random irregularity (scenario key `seed`; in [grid] too)
    v = {min = 40.0, max = 120.0}                       # uniform
    wavelength = {min = 0.05, max = 2.0, log = true}    # log-uniform
    contact = ["hertz", "linear"]                       # a uniform choice

A key that is not a scenario key names a *linked axis*: its values are tables of scenario
keys applied together, e.g. vehicles ``vehicle = [{label = "light", m = [...], k = [...]}, ...]``.

Key names and value types are checked when the file is read (ValueError, one line, naming the
key); physical validity (e.g. v < v_cr) is checked per case, so an invalid case is recorded
as an error and the sweep goes on.  Each case is identified by :func:`case_id`, a hash of its
full scenario dict, which is what lets an interrupted sweep resume.
"""
from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import logging
import math
import random
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..choices import parse_choice
from .cases import Case
from ..errors import ScenarioError
from ..io.resolve import load_scenario
from ..model.choices import FIELD_CHOICES
from ..files import read_toml
from ..model.scenario import FIELD_TYPES, Scenario
from ..model.vehicle_fmu import flatten_entries, normalize_entry, set_entry, split_entry

log = logging.getLogger(__name__)

#: Column names a results row uses for itself; an axis may not take one of them.
RESERVED_NAMES = frozenset({
    "case_id", "status", "error", "scenario", "crc32", "w0_bar_max", "P_max", "P_min",
    "contact_loss_s", "iterations_mean", "iterations_max", "steps", "flagged_steps",
    "wall_s", "case_s", "worker", "finished_at",
})


@dataclass(frozen=True)
class Range:
    """A sampling range [lo, hi]; log-uniform if ``log``; integers for int keys."""

    lo: float
    hi: float
    log: bool = False
    integer: bool = False


@dataclass(frozen=True)
class Axis:
    """One swept dimension: a scenario key (``linked`` False) with its values, or a linked
    axis whose values are override tables, shown in the results under ``labels``."""

    name: str
    values: tuple[Any, ...]  # grid: the values; random: the choices (empty for a Range)
    labels: tuple[Any, ...] = ()
    linked: bool = False
    sample_range: Range | None = None

    def overrides(self, index: int) -> dict[str, Any]:
        return dict(self.values[index]) if self.linked else {self.name: self.values[index]}

    def label(self, index: int) -> Any:
        return self.labels[index] if self.linked else self.values[index]


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file. ``base`` is the full scenario dict with the scalar overrides."""

    name: str
    base: Mapping[str, Any]
    axes: tuple[Axis, ...] = ()
    mode: str = "single"  # "grid" | "random" | "single"
    samples: int = 1
    seed: int = 0
    # [random] seed = {count = N}: every draw run for each of these realisation seeds
    realisations: Axis | None = None

    @property
    def param_keys(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes) + (("seed",) if self.realisations is not None else ())

    def with_overrides(self, **changes: Any) -> "SweepSpec":
        """The same sweep with scalar overrides (e.g. ``backend``) applied to every case."""
        for key, value in changes.items():
            if any(key == a.name or (a.linked and any(key in dict(t) for t in a.values)) for a in self.axes):
                raise ScenarioError(f"`{key}` is swept in the sweep file and cannot also be set for all cases")
        base = {**self.base, **{k: normalize(k, v, "override") for k, v in changes.items()}}
        return SweepSpec(self.name, base, self.axes, self.mode, self.samples, self.seed, self.realisations)


# -- values ----------------------------------------------------------------------------------
def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _unknown_key(key: str, where: str) -> ScenarioError:
    near = difflib.get_close_matches(key, FIELD_TYPES, n=1)
    hint = f"; did you mean `{near[0]}`?" if near else f"; allowed keys: {', '.join(FIELD_TYPES)}"
    return ScenarioError(f"{where}: unknown scenario key `{key}`{hint}")


def normalize(key: str, value: Any, where: str) -> Any:
    """``value`` of scenario key ``key`` in the form ``Scenario.to_dict`` gives (floats as
    float, tuples as lists of floats); a wrong key or type raises a one-line ValueError."""
    if split_entry(key):  # one start value of a vehicle FMU (wheelrail.model.vehicle_fmu)
        return normalize_entry(key, value, where)
    kind = FIELD_TYPES.get(key)
    if kind is None:
        raise _unknown_key(key, where)
    if kind == "dict" and isinstance(value, dict):  # a table key (vehicle_fmu_map, vehicle_fmu_parameters)
        return dict(value)
    if kind == "float" and _is_number(value):
        return float(value)
    if kind == "int" and isinstance(value, int) and not isinstance(value, bool):
        return value
    if key in FIELD_CHOICES:
        try:
            return parse_choice(FIELD_CHOICES[key], key, value, what="scenario key").value
        except ValueError as exc:
            raise ScenarioError(f"{where}: {exc}", key=key) from None
    if kind == "str" and isinstance(value, str):
        return value
    if kind == "tuple[float, ...]":
        if _is_number(value):
            return [float(value)]
        if isinstance(value, list) and value and all(_is_number(x) for x in value):
            return [float(x) for x in value]
    expected = {"float": "a number", "int": "an integer", "str": "a string"}.get(kind, "a list of numbers")
    raise ScenarioError(f"{where}: scenario key `{key}` must be {expected}, got {value!r}")


def case_id(scenario: Mapping[str, Any]) -> str:
    """A 16-hex-digit id: SHA-256 of the scenario dict as canonical JSON (sorted keys)."""
    text = json.dumps(dict(scenario), sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# -- parsing ---------------------------------------------------------------------------------
def _linked_axis(name: str, tables: list, where: str) -> Axis:
    values, labels = [], []
    for i, table in enumerate(tables):
        if not isinstance(table, dict) or not table:
            raise ScenarioError(f"{where}: `{name}` is not a scenario key, so it must be a list of tables "
                                f"of scenario keys")
        table = dict(table)
        label = table.pop("label", None)
        values.append(tuple((k, normalize(k, v, f"{where} `{name}`[{i}]")) for k, v in table.items()))
        labels.append(label)
    if all(isinstance(x, str) for x in labels):
        shown: tuple[Any, ...] = tuple(labels)
    else:
        shown = tuple(range(len(values)))
    if len(set(shown)) != len(shown):
        raise ScenarioError(f"{where}: the labels of `{name}` must be distinct, got {list(shown)}")
    return Axis(name, tuple(values), labels=shown, linked=True)


def _list_axis(name: str, value: Any, where: str) -> Axis:
    if not isinstance(value, list) or not value:
        raise ScenarioError(f"{where}: `{name}` must be a non-empty list of values, got {value!r}")
    if name in FIELD_TYPES or split_entry(name):
        return Axis(name, tuple(normalize(name, v, f"{where} `{name}`") for v in value))
    if all(isinstance(v, dict) for v in value):
        return _linked_axis(name, value, where)
    raise _unknown_key(name, where)


def _seeds_axis(spec: Any, where: str) -> Axis:
    """``seed = {count = N[, start = S]}``: the realisation seeds S .. S+N-1 of the scenario key
    `seed` (Monte Carlo over a random irregularity)."""
    if not isinstance(spec, dict) or set(spec) - {"count", "start"} or "count" not in spec:
        raise ScenarioError(f"{where}: `seed` must be {{count = N[, start = S]}} or a list of seeds")
    count, start = spec["count"], spec.get("start", 0)
    for key, value, low in (("count", count, 1), ("start", start, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ScenarioError(f"{where}: `seed` {key} must be an integer >= {low}, got {value!r}")
    return Axis("seed", tuple(range(start, start + count)))


def _range_axis(name: str, spec: dict, where: str) -> Axis:
    extra = set(spec) - {"min", "max", "log"}
    if extra or "min" not in spec or "max" not in spec:
        raise ScenarioError(f"{where}: `{name}` must be {{min = ..., max = ...[, log = true]}} or a list of choices")
    kind = "float" if split_entry(name) else FIELD_TYPES.get(name)
    if kind is None:
        raise _unknown_key(name, where)
    if kind not in ("float", "int"):
        raise ScenarioError(f"{where}: `{name}` is not a number key; give a list of choices instead of a range")
    lo, hi, use_log = spec["min"], spec["max"], spec.get("log", False)
    integer = kind == "int"
    if not (_is_number(lo) and _is_number(hi)) or (integer and not (isinstance(lo, int) and isinstance(hi, int))):
        raise ScenarioError(f"{where}: `{name}` min and max must be {'integers' if integer else 'numbers'}, "
                            f"got {lo!r}, {hi!r}")
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise ScenarioError(f"{where}: `{name}` needs finite min <= max, got min = {lo!r}, max = {hi!r}")
    if not isinstance(use_log, bool) or (use_log and lo <= 0):
        raise ScenarioError(f"{where}: `{name}` log = true needs min > 0 (and log must be true or false)")
    return Axis(name, (), sample_range=Range(float(lo), float(hi), use_log, integer))


def _positive_int(table: dict, key: str, where: str, default: int | None = None) -> int:
    value = table.pop(key, default)
    if value is None:
        raise ScenarioError(f"{where}: `{key}` is required (an integer >= 1)")
    if isinstance(value, bool) or not isinstance(value, int) or (key == "samples" and value < 1):
        raise ScenarioError(f"{where}: `{key}` must be an integer{' >= 1' if key == 'samples' else ''}, got {value!r}")
    return value


def _base_scenario(data: dict, base_dir: Path, source: str) -> dict[str, Any]:
    spec = data.pop("scenario", None)
    if spec is None:
        return Scenario().to_dict()
    if not isinstance(spec, str):
        raise ScenarioError(f"{source}: `scenario` must be a built-in name or a TOML path, got {spec!r}")
    path = Path(spec)
    if not path.is_absolute() and (base_dir / path).is_file():
        spec = str(base_dir / path)
    return load_scenario(spec).to_dict()


def parse_sweep(data: Mapping[str, Any], name: str = "sweep", base_dir: Path | str = ".") -> SweepSpec:
    """Parse a sweep file's content (see the module docstring)."""
    data = dict(data)
    source = f"sweep {name}"
    base = _base_scenario(data, Path(base_dir), source)
    grid, rand = data.pop("grid", None), data.pop("random", None)
    for key, value in data.items():
        if isinstance(value, dict) and FIELD_TYPES.get(key) != "dict":
            raise ScenarioError(f"{source}: unknown table [{key}]; use [grid] or [random]")
        value = normalize(key, value, source)
        base[key] = {**(base.get(key) or {}), **value} if isinstance(value, dict) else value  # a table: its entries
    grid = flatten_entries(grid) if isinstance(grid, dict) else grid
    rand = flatten_entries(rand) if isinstance(rand, dict) else rand
    if grid is not None and rand is not None:
        raise ScenarioError(f"{source}: use either [grid] or [random], not both")
    if grid is not None:
        if not isinstance(grid, dict) or not grid:
            raise ScenarioError(f"{source}: [grid] must hold at least one key = [values]")
        axes = tuple(_seeds_axis(v, f"{source} [grid]") if k == "seed" and isinstance(v, dict)
                     else _list_axis(k, v, f"{source} [grid]") for k, v in grid.items())
        spec = SweepSpec(name, base, axes, "grid")
    elif rand is not None:
        where = f"{source} [random]"
        rand = dict(rand)
        samples = _positive_int(rand, "samples", where)
        realisations = _seeds_axis(rand.pop("seed"), where) if isinstance(rand.get("seed"), dict) else None
        seed = _positive_int(rand, "seed", where, default=0)
        if not rand and realisations is None:
            raise ScenarioError(f"{where}: give at least one key with a range or a list of choices")
        axes = tuple(
            _range_axis(k, v, where) if isinstance(v, dict) else _list_axis(k, v, where) for k, v in rand.items()
        )
        spec = SweepSpec(name, base, axes, "random", samples, seed, realisations)
    else:
        spec = SweepSpec(name, base)
    for axis in spec.axes:
        if axis.name in RESERVED_NAMES:
            raise ScenarioError(f"{source}: `{axis.name}` names a results column; call the axis something else")
    return spec


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and parse a SWEEP.toml file."""
    p = Path(path)
    return parse_sweep(read_toml(p, "sweep"), p.stem, p.parent)


# -- expansion -------------------------------------------------------------------------------
def _draw(axis: Axis, seed: int, n: int) -> list[int | float]:
    """n draws for one axis from its own stream, so adding a key or raising ``samples``
    leaves the earlier draws unchanged.  Choices come back as indices."""
    rng = random.Random(f"wheelrail-sweep:{seed}:{axis.name}")  # str seeds hash with SHA-512: stable
    u = [rng.random() for _ in range(n)]
    r = axis.sample_range
    if r is None:
        return [min(int(x * len(axis.values)), len(axis.values) - 1) for x in u]
    if r.integer:
        return [int(r.lo) + min(int(x * (r.hi - r.lo + 1)), int(r.hi - r.lo)) for x in u]
    if r.log:
        return [math.exp(math.log(r.lo) + x * (math.log(r.hi) - math.log(r.lo))) for x in u]
    return [r.lo + x * (r.hi - r.lo) for x in u]


def _combinations(spec: SweepSpec) -> list[list[tuple[Axis, int | float]]]:
    """Per case, per axis: an index into the axis's values, or a drawn number for a Range."""
    if spec.mode == "grid":
        return [list(zip(spec.axes, idx)) for idx in itertools.product(*(range(len(a.values)) for a in spec.axes))]
    if spec.mode == "random":
        draws = [_draw(a, spec.seed, spec.samples) for a in spec.axes]
        combos = [[(a, d[i]) for a, d in zip(spec.axes, draws)] for i in range(spec.samples)]
        seeds = spec.realisations
        if seeds is None:
            return combos
        return [[*combo, (seeds, j)] for combo in combos for j in range(len(seeds.values))]
    return [[]]


def expand(spec: SweepSpec) -> list[Case]:
    """The sweep's cases in order, without duplicates (same scenario -> same id)."""
    cases: list[Case] = []
    seen: set[str] = set()
    combos = _combinations(spec)
    for combo in combos:
        scenario = dict(spec.base)
        params: list[tuple[str, Any]] = []
        for axis, pick in combo:
            if axis.sample_range is not None:
                value = int(pick) if axis.sample_range.integer else float(pick)
                set_entry(scenario, axis.name, value)
                params.append((axis.name, value))
            else:
                for key, value in axis.overrides(int(pick)).items():
                    set_entry(scenario, key, value)  # a key, or one start value of a vehicle FMU
                params.append((axis.name, axis.label(int(pick))))
        cid = case_id(scenario)
        if cid in seen:
            continue
        seen.add(cid)
        cases.append(Case(cid, tuple(params), scenario))
    if len(combos) > len(cases):
        log.info("%d duplicate cases dropped (same scenario, same id)", len(combos) - len(cases))
    return cases


# -- reproduction ----------------------------------------------------------------------------
def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return (repr(value) if math.isfinite(value)
                else ("nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # JSON string escapes are valid TOML
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in value) + "]"
    if isinstance(value, dict):  # an inline table (a vehicle FMU's map and start values)
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {value!r} as TOML")


def _toml_key(key: str) -> str:
    return key if key and all(c.isalnum() or c in "_-" for c in key) else json.dumps(key, ensure_ascii=False)


def scenario_toml(scenario: Mapping[str, Any], header: Sequence[str] = ()) -> str:
    """A scenario TOML file (flat keys) that ``wheelrail run`` reads back to the same dict."""
    lines = [f"# {h}" for h in header]
    lines += [f"{key} = {_toml_value(value)}" for key, value in scenario.items()]
    return "\n".join(lines) + "\n"
