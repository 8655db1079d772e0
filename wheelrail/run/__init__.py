"""The run layer: one scenario on its backend (:mod:`.scenario`), and scenarios as lockstep
batches (:mod:`.batch`).  It sits above the FMI host side and the I/O layer and below the sweeps;
fmpy is imported only for the ``fmu`` backend or a vehicle FMU, never for ``direct`` or ``batch``."""
from __future__ import annotations

from .batch import CaseOutcome, run_batch, run_single
from .scenario import RunOutput, interrupt_between_steps, run_scenario

__all__ = ["CaseOutcome", "RunOutput", "interrupt_between_steps", "run_batch", "run_scenario", "run_single"]
