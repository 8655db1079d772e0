"""The one error hierarchy of wheelrail (standard library only, importable from every layer).

=====================  ==========================================================  =========
class                  meaning                                                     CLI exit
=====================  ==========================================================  =========
WheelrailError         base of everything below
ScenarioError          bad input: a scenario key, a file, an option (one line,     2
                       naming the key or file); also a ``ValueError``
InterfaceError         an FMU that does not fit the scenario or the coupling       2
                       (missing variable, wrong unit, built for another vehicle)
FMUError               an FMU call failed while running; carries what it logged    1
ConvergenceError       a coupling step did not converge; carries t and residuals   1
SimulationError        any other failure during a run; carries the simulated time  1
StepRefused            a component refuses one step, its state unchanged (an FMU
                       reports fmi2Discard); not an input error
=====================  ==========================================================  =========

The physics packages raise plain ``ValueError`` for invalid parameters (they import nothing
of wheelrail); the model layer turns those into :class:`ScenarioError` naming the key.
"""
from __future__ import annotations


class WheelrailError(Exception):
    """Base class of every error wheelrail raises on purpose."""


class ScenarioError(WheelrailError, ValueError):
    """Bad input (scenario key, file, command-line option).  ``key`` names the offending
    scenario key when there is one (FMU slaves translate it to their variable name)."""

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key

    def __reduce__(self):  # picklable with its key (crosses process boundaries)
        return (type(self), (str(self), self.key))


class InterfaceError(ScenarioError):
    """An FMU's variables or build record do not fit the coupling or the scenario."""


class FMUError(WheelrailError, RuntimeError):
    """An FMU call failed; the message carries what the FMU logged."""


class SimulationError(WheelrailError, RuntimeError):
    """A run failed at simulated time ``t`` [s] for a reason that is not bad input."""

    def __init__(self, message: str, t: float) -> None:
        super().__init__(message)
        self.t = t

    def __reduce__(self):
        return (type(self), (str(self), self.t))


class ConvergenceError(WheelrailError, RuntimeError):
    """A coupling step did not converge: carries the time, iterations and residuals."""

    def __init__(self, t: float, iterations: int, residuals: list[float]) -> None:
        self.t, self.iterations, self.residuals = t, iterations, list(residuals)
        hist = ", ".join(f"{r:.3g}" for r in residuals[-8:])
        super().__init__(
            f"coupling did not converge at t = {t:.6g} s after {iterations} iterations; "
            f"residual/tolerance history (last 8): [{hist}]"
        )

    def __reduce__(self):  # picklable, so it crosses process and Dask worker boundaries
        return (type(self), (self.t, self.iterations, self.residuals))


class StepRefused(WheelrailError):
    """Raised by a component's ``do_step`` to refuse that step (its state is unchanged);
    an FMU reports the message and fmi2Discard."""
