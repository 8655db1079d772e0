"""The small interface the coupling code knows subsystems by.

A subsystem has coupling inputs (one per contact: ``input_names``) and named outputs.  The in-process backend is
:mod:`wheelrail.cosim.direct`, the FMU backend :mod:`wheelrail.host.fmpy_subsystem`; both
implement :class:`Subsystem`, so the coupling never branches on the backend.
"""
from __future__ import annotations

from typing import Any, Protocol, Sequence


class Subsystem(Protocol):
    """What a coupling scheme needs of a subsystem."""

    name: str
    input_names: tuple[str, ...]

    def set_inputs(self, values: Sequence[float]) -> None:
        """The coupling inputs, one value per name of ``input_names``."""

    def get_outputs(self, names: Sequence[str]) -> list[float]: ...

    def start(self) -> None:
        """End initialisation: the inputs set so far are the values at the start time."""

    def do_step(self, t: float, h: float) -> None: ...

    def get_state(self) -> Any: ...

    def set_state(self, state: Any) -> None: ...

    def free_state(self, state: Any) -> None: ...

    def terminate(self) -> None: ...
