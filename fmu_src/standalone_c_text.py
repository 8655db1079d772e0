"""The C text of a standalone FMU's data (wr_data.c): numbers, arrays and the variable table
(wr_fmu.h's WrVar rows) the builders (:mod:`fmu_src.standalone_build`,
:mod:`fmu_src.standalone_coupled`) write."""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Sequence

from wheelrail.model.fmu_variables import CALCULATED, INPUT, OUTPUT, PARAMETER, Var


@dataclass(frozen=True)
class CVar:
    """One row of the C variable table."""

    var: Var
    kind: str
    start: float | int | str
    choices: tuple[str, ...] = ()  # a String's accepted values

    @property
    def fmi_type(self) -> str:
        v = self.var
        return "String" if v.is_string else "Boolean" if v.is_boolean else "Integer" if v.is_integer else "Real"



def c_number(x: float) -> str:
    text = repr(float(x))
    if text in ("inf", "-inf", "nan"):
        raise ValueError(f"cannot write {text} into the C data")
    return text if any(c in text for c in ".e") else text + ".0"


def c_array(name: str, values: Sequence[float]) -> str:
    body = ", ".join(c_number(v) for v in values) or "0.0"  # C has no empty arrays
    return f"const double {name}[] = {{{body}}};\n"


def c_ints(name: str, values: Sequence[int]) -> str:
    body = ", ".join(str(int(v)) for v in values) or "0"
    return f"const int {name}[] = {{{body}}};\n"


def c_table(table: Sequence[CVar], symbol: str = "wr_vars") -> str:
    """The C variable table ``symbol`` and its length (wr_vars: wr_n_vars; wr_track_vars: wr_track_n_vars)."""
    lines, choices = [], []
    for i, row in enumerate(table):
        var = row.var
        if var.is_string:
            names = ", ".join(json.dumps(c) for c in row.choices)
            choices.append(f"static const char *const {symbol}_choices_{i}[] = {{{names}, NULL}};")
            start, ref = str(row.choices.index(row.start)) + ".0", f"{symbol}_choices_{i}"
        else:
            start, ref = ("0.0" if row.start is None else c_number(float(row.start))), "NULL"
        ctype = {"Real": "WR_REAL", "Integer": "WR_INTEGER", "Boolean": "WR_BOOLEAN",
                 "String": "WR_STRING"}[row.fmi_type]
        causality = {PARAMETER: "WR_PARAMETER", INPUT: "WR_INPUT", OUTPUT: "WR_OUTPUT",
                     CALCULATED: "WR_CALCULATED"}[var.causality]
        lines.append(f"    {{{json.dumps(var.name)}, {ctype}, {causality}, {row.kind}, {start}, {ref}}},")
    count = symbol.replace("vars", "n_vars")
    return "\n".join([*choices, f"const WrVar {symbol}[] = {{", *lines, "};", f"const int {count} = {len(table)};", ""])
