"""What every FMU instance of the FMU backend shares, whatever its FMI version: the extracted
copy it is read from (:class:`ExtractedFMU`), the FMU's logged messages, the status checks
that turn a failed call into :class:`~wheelrail.errors.FMUError` with the message the FMU
logged, and the end of the instance (the hot calls: :mod:`wheelrail.host.hot_calls`).
:class:`~wheelrail.host.fmpy_subsystem.FMUSubsystem`
(FMI 2.0) and :class:`~wheelrail.host.fmpy3_subsystem.FMU3Subsystem` (FMI 3.0) build on it;
:func:`wheelrail.host.subsystems.open_subsystem` picks the one for an FMU's ``fmiVersion``.
"""
from __future__ import annotations

import logging
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException

from ..errors import FMUError, StepRefused

log = logging.getLogger(__name__)

#: fmi2Discard and fmi3Discard: a step the FMU did not take, its state unchanged.
DISCARD = 2
#: fmi2Warning and fmi3Warning: a status above it is a failed call (as fmpy checks them).
WARNING = 1


@dataclass(frozen=True)
class ExtractedFMU:
    """An FMU file extracted once: ``folder`` (private, removed by :meth:`remove` or by the
    subsystem that takes it) and ``md``, fmpy's ModelDescription read from it."""

    path: Path
    folder: Path
    md: Any

    @classmethod
    def open(cls, path: str | Path) -> "ExtractedFMU":
        folder = Path(extract(str(path)))
        try:
            return cls(Path(path), folder, read_model_description(str(folder)))
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)

    @property
    def fmi3(self) -> bool:
        """Whether the FMU is an FMI 3.0 one (its modelDescription's fmiVersion)."""
        return is_fmi3(self.md)


def is_fmi3(md: Any) -> bool:
    """Whether fmpy's ModelDescription ``md`` is of an FMI 3.0 FMU."""
    return str(md.fmiVersion).startswith("3.")


class FMIInstance:
    """One FMU instance's shared part: owns the extracted copy and the FMU's messages.

    Here: ``name``, ``path``, ``input_names`` and ``_vars`` (the variables by name); a subclass
    sets ``self.fmu`` (fmpy's slave) and ``self._instantiated`` in ``_open`` and
    implements the Subsystem calls."""

    PREFIX = "fmi"  # the FMI functions' prefix in messages: fmi2 | fmi3

    def __init__(
        self,
        fmu: ExtractedFMU | str | Path,
        input_names: Sequence[str],
        parameters: Mapping[str, Any],
        instance_name: str | None = None,
        stop_time: float | None = None,
    ) -> None:
        """``fmu``: an :class:`ExtractedFMU`, which this instance then owns (its folder goes
        with :meth:`terminate`), or an FMU file, extracted here."""
        self._files = fmu if isinstance(fmu, ExtractedFMU) else ExtractedFMU.open(fmu)
        self._instantiated = False
        self._messages: list[str] = []
        self.name = instance_name or self._files.md.coSimulation.modelIdentifier
        self.path = self._files.path
        self.input_names = tuple(input_names)
        self._vars = {v.name: v for v in self._files.md.modelVariables}
        try:
            self._open(parameters, input_names, instance_name, stop_time)
        except BaseException:
            self.terminate()
            raise

    def _open(self, parameters: Mapping[str, Any], input_names: Sequence[str], instance_name: str | None,
              stop_time: float | None) -> None:
        raise NotImplementedError

    # -- messages and status checks ------------------------------------------------------
    def _record(self, status: int, message: bytes | None) -> None:
        """The FMU's logger callback, whatever its signature: keep and log the message."""
        text = message.decode("utf-8", "replace") if message else ""
        self._messages.append(text)
        (log.warning if status >= 1 else log.debug)("%s: %s", self.name, text)

    def _last(self, default: str) -> str:
        return self._messages[-1] if self._messages else default

    def _call(self, fn, *args, **kwargs):  # noqa: ANN001
        try:
            return fn(*args, **kwargs)
        except FMICallException as exc:
            detail = self._messages[-1] if self._messages else str(exc)
            raise FMUError(f"{self.name}: {detail}") from None

    def _failed(self, status: int, call: str) -> None:
        """Raise FMUError with the FMU's message if a bare call's ``status`` is a failure."""
        if status > WARNING:
            raise FMUError(f"{self.name}: {self._last(f'{self.PREFIX}{call} failed')}")

    def _step_failed(self, status: int, t: float, h: float) -> FMUError:
        """The error of a failed doStep (its ``status``): StepRefused for a Discard (the step not
        taken, the FMU still at ``t``), FMUError otherwise, each with the FMU's message."""
        if status == DISCARD:
            return StepRefused(f"{self.name}: doStep({t}, {h}) refused: {self._last(self.PREFIX + 'Discard')}")
        return FMUError(f"{self.name}: doStep({t}, {h}) failed: {self._last('')}")

    def terminate(self) -> None:
        """End the instance (if any), free it and remove the extracted folder; idempotent."""
        if self._instantiated:
            self._instantiated = False
            try:
                self.fmu.terminate()
            except FMICallException:
                pass
            self.fmu.freeInstance()
        self._files.remove()
