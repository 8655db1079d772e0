"""The small interface the coupling code knows subsystems by, and the in-process backend.

A subsystem has one coupling input and named outputs.  The FMU backend (fmpy) lives in
:mod:`wheelrail.fmu_backend`; both implement :class:`Subsystem`, so the coupling never
branches on the backend.
"""
from __future__ import annotations

from typing import Any, Protocol, Sequence

from cosim_component import SampledComponent


class Subsystem(Protocol):
    """What a coupling scheme needs of a subsystem."""

    name: str
    input_name: str

    def set_input(self, value: float) -> None: ...

    def get_outputs(self, names: Sequence[str]) -> list[float]: ...

    def start(self) -> None:
        """End initialisation: the inputs set so far are the values at the start time."""

    def do_step(self, t: float, h: float) -> None: ...

    def get_state(self) -> Any: ...

    def set_state(self, state: Any) -> None: ...

    def free_state(self, state: Any) -> None: ...

    def terminate(self) -> None: ...


class DirectSubsystem:
    """In-process backend: the same physics component the FMU wraps, without FMI."""

    def __init__(self, name: str, input_name: str, component: SampledComponent) -> None:
        self.name, self.input_name, self.component = name, input_name, component

    def set_input(self, value: float) -> None:
        self.component.set_input(value)

    def get_outputs(self, names: Sequence[str]) -> list[float]:
        out = self.component.outputs()
        return [out[n] for n in names]

    def start(self) -> None:
        self.component.start()

    def do_step(self, t: float, h: float) -> None:
        self.component.do_step(t, h)

    def get_state(self) -> Any:
        return self.component.get_state()

    def set_state(self, state: Any) -> None:
        self.component.set_state(state)

    def free_state(self, state: Any) -> None:
        pass

    def terminate(self) -> None:
        pass
