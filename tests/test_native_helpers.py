"""fmu_src/native/fmi2_python_helpers.py, the native layer's Python part, tested directly.

The binary runs this file (shipped in each FMU's resources) into a private namespace; here it
is imported as a module: the slave-class rule, the variable-kind table and the status and
message of an exception (among them: an exception is never a warning).
"""
from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import pytest

from fmu_src.native import fmi2_python_helpers as helpers

SLAVES = '''
from abc import abstractmethod
from pythonfmu import Fmi2Slave


class AbstractProbe(Fmi2Slave):
    @abstractmethod
    def extra(self): ...


class Base(Fmi2Slave):
    def do_step(self, current_time, step_size):
        return True


class Derived(Base):
    pass
'''


@pytest.fixture
def resources(tmp_path: Path):
    """A resources folder with module ``wheelrail_helpers_probe``; sys.path/sys.modules restored."""
    (tmp_path / "wheelrail_helpers_probe.py").write_text(textwrap.dedent(SLAVES))
    (tmp_path / "wheelrail_helpers_none.py").write_text("X = 1\n")
    path, modules = list(sys.path), set(sys.modules)
    yield str(tmp_path)
    sys.path[:] = path
    for name in set(sys.modules) - modules:
        sys.modules.pop(name)


def test_load_class_takes_the_longest_mro_and_keeps_one_path_entry(resources: str) -> None:
    first = helpers.load_class(resources, "wheelrail_helpers_probe")
    again = helpers.load_class(resources, "wheelrail_helpers_probe")
    assert first.__name__ == "Derived" and again is first  # not the abstract one, not Base
    assert sys.path.count(resources) == 1 and sys.path[0] == resources


def test_load_class_without_a_slave_raises(resources: str) -> None:
    with pytest.raises(TypeError, match="no concrete Fmi2Slave subclass in module 'wheelrail_helpers_none'"):
        helpers.load_class(resources, "wheelrail_helpers_none")


class Real:
    pass


class Integer:
    pass


class Boolean:
    pass


class String:
    pass


class MyReal(Real):  # a subclass counts as its base's kind
    pass


class Slave:
    def __init__(self, table: object) -> None:
        self.vars = table


def test_kinds_table() -> None:
    table = {0: Real(), 2: Integer(), 3: Boolean(), 4: String(), 6: MyReal(), 7: object()}
    assert helpers.kinds(Slave(table)) == bytes([1, 0, 2, 3, 4, 0, 1, 0])


@pytest.mark.parametrize("table", [None, {}, [Real()], {"a": Real()}, {True: Real()}, {-1: Real()},
                                   {helpers.MAX_REFERENCE: Real()}])
def test_kinds_without_a_usable_table_is_none(table: object) -> None:
    assert helpers.kinds(Slave(table)) is None


def _raised(exc: BaseException) -> BaseException:
    try:
        raise exc
    except BaseException as caught:  # noqa: BLE001 - the exception is the test's subject
        return caught


class StepRefused(Exception):
    pass


class Refusal(StepRefused):
    pass


def _with_status(status: object) -> Exception:
    exc = RuntimeError("carried")
    exc.fmi2_status = status  # type: ignore[attr-defined]
    return exc


def test_describe_an_exception_with_its_place() -> None:
    status, text = helpers.describe(_raised(ValueError("bad `gain`")))
    assert status == helpers.ERROR
    assert text.startswith("ValueError: bad `gain` (at test_native_helpers.py:")
    assert text.endswith(" in _raised)")
    assert helpers.describe(ValueError()) == (helpers.ERROR, "ValueError")  # no message, no traceback


@pytest.mark.parametrize(("exc", "status"), [
    (StepRefused("x"), helpers.DISCARD), (Refusal("x"), helpers.DISCARD),
    (_with_status(2), helpers.DISCARD), (_with_status(4), helpers.FATAL), (_with_status(3), helpers.ERROR),
    (_with_status(True), helpers.ERROR), (_with_status(0), helpers.ERROR), (_with_status(5), helpers.ERROR),
    (_with_status("2"), helpers.ERROR),
])
def test_describe_status(exc: Exception, status: int) -> None:
    assert helpers.describe(exc)[0] == status


def test_an_exception_with_warning_status_is_an_error() -> None:
    status, text = helpers.describe(_with_status(helpers.WARNING))
    assert status == helpers.ERROR
    assert text == "RuntimeError: carried [raised with fmi2_status = 1: a raised call is unfinished, so fmi2Error]"


def test_describe_survives_a_broken_str() -> None:
    class Broken(Exception):
        def __str__(self) -> str:
            raise RuntimeError("no")

    assert helpers.describe(Broken()) == (helpers.ERROR, "Broken: <unprintable>")


def test_the_file_runs_on_its_own_as_the_binary_runs_it() -> None:
    """As fmi2_python.c does: compile the file and run it into a fresh namespace."""
    from fmu_src.native.compile import HELPERS

    namespace: dict[str, object] = {"__name__": "fmi2_python_helpers", "__file__": str(HELPERS)}
    exec(compile(HELPERS.read_text(), str(HELPERS), "exec"), namespace)  # noqa: S102 - the binary's own way
    assert all(callable(namespace[name]) for name in ("load_class", "kinds", "describe"))
