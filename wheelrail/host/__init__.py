"""The FMI host side: FMUs driven through fmpy, the checks before a run, the FMU cache, and
running a scenario on either backend."""
