"""The ``wheelrail`` command: a thin layer over the Python API (:mod:`wheelrail.cli.main`).

A Ctrl-C while the command is still starting (importing) ends it quietly with exit code
130, like one during a run; :func:`wheelrail.cli.main.main` takes over from there.
"""
from __future__ import annotations

import signal as _signal
import sys as _sys


def _interrupted_while_starting(signum, frame):  # noqa: ANN001
    _sys.stderr.write("wheelrail: interrupted\n")
    raise SystemExit(130)


if _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    _signal.signal(_signal.SIGINT, _interrupted_while_starting)

from .main import main  # noqa: E402

__all__ = ["main"]
