"""The project's own FMI 2.0 co-simulation binary for pythonfmu slaves (``fmi2_python.c``).

pythonfmu stays the exporter (``Fmi2Slave``, the builder, the FMU layout); only the native
library in ``binaries/linux64/`` is replaced, by :func:`install_native_library` right after
pythonfmu has written an FMU.  It drives the slave class unchanged, and differs from
pythonfmu 0.7's binary in:

* **Interpreter ownership.**  In a Python host (fmpy) it uses the host's interpreter, taking
  the GIL around every call; in a C host it initialises Python once and never finalises it.
  No destructor, no exit handler, nothing left in Python that points into the library
  (linked with ``-z nodelete``): no invalid access at process exit.  It is linked to
  libpython, so C hosts need no LD_PRELOAD; a C host gets the environment (venv) of the
  Python that compiled it while that still exists, else PYTHONHOME/PYTHONPATH as usual.
* **Truthful statuses**, the convention a slave may use (it costs nothing under pythonfmu's
  binary, which ignores return values other than do_step's; under this binary the slave
  finds the attribute ``native_statuses = True`` set on it right after construction):

  - a method returning a non-bool int 0..4, e.g. ``pythonfmu.enums.Fmi2Status.error``,
    gives that status (``set_real``/``set_*``, ``setup_experiment``,
    ``enter/exit_initialization_mode``, ``terminate``, ``do_step``, ``_set_fmu_state``);
    ``do_step`` returning False (or None, as in pythonfmu) gives fmi2Discard;
  - an exception gives fmi2Error with its message (category ``logStatusError``); an
    exception whose class or a base class is named ``StepRefused`` gives fmi2Discard; an
    exception with an int attribute ``fmi2_status`` (2..4) gives that status, and 1 gives
    fmi2Error (a raised call did not complete: the FMI state never advances after one);
  - calls in the wrong FMI state, unknown value references and references of another type
    give fmi2Error with a message, without calling Python and without changing the
    instance; after the slave reported fmi2Error the instance accepts only getters,
    FMU-state functions, fmi2Reset and fmi2FreeInstance (FMI 2.0's error state); a failure
    inside the layer (an allocation) is logged and gives the error state too.

* **Logging.**  ``self.log(...)`` messages reach the host's logger as with pythonfmu (only
  with loggingOn, filtered by fmi2SetDebugLogging's categories); this layer's messages,
  which explain a non-OK status, always do.  '%' is written '%%' (the message is a format).
* **GUID.**  fmi2Instantiate checks the GUID against ``resources/../modelDescription.xml``,
  or ``resources/`` :data:`GUID_FILE` (written by :func:`install_native_library`) when
  the host extracted no modelDescription.xml; a wrong GUID gives NULL and a logged error.
* **Python part.**  :mod:`fmu_src.native.fmi2_python_helpers` (slave class, variable kinds,
  exception statuses), shipped as ``resources/`` :data:`HELPERS_FILE`; both file names are
  defined once, in :mod:`fmu_src.native.compile`, which passes them to the C source.
* **FMU state.**  ``_get_fmu_state``/``_set_fmu_state``/``_fmu_state_to_bytes``/
  ``_fmu_state_from_bytes`` as pythonfmu calls them; the serialised form is the slave's bytes
  plus a 24-byte trailer (FMI state, last successful time).  Each instance keeps a list of
  its live states: a freed or foreign state pointer gives fmi2Error and is never read.
"""
from __future__ import annotations

from .compile import (
    GUID_FILE,
    HELPERS_FILE,
    SOURCE,
    compile_native_library,
    install_native_library,
    unavailable_reason,
)

__all__ = ["GUID_FILE", "HELPERS_FILE", "SOURCE", "compile_native_library", "install_native_library",
           "unavailable_reason"]
