"""``wheelrail``: parse the command line, call one function of the Python API, map errors to
exit codes.

=====  ===========================================================================
exit   meaning
=====  ===========================================================================
0      done
1      the run failed (convergence, an FMU call, a failed sweep): one line, the reason
       and the simulated time
2      bad input (scenario key, file, option): one line naming it, nothing written
130    interrupted (Ctrl-C, or SIGTERM for a sweep): nothing partial left behind
=====  ===========================================================================

Commands live in modules with ``register(subparsers) -> {name: handler}``
(:data:`COMMAND_MODULES`); a handler takes the parsed arguments and returns an exit code.
"""
from __future__ import annotations

import argparse
import importlib
import logging
import signal
import sys
from typing import Callable, Sequence

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

#: Modules adding sub-commands (see the module docstring).
COMMAND_MODULES: tuple[str, ...] = (
    "wheelrail.cli.commands", "wheelrail.cli.sweep", "wheelrail.cli.stats", "wheelrail.cli.ssp", "wheelrail.cli.report",
    "wheelrail.cli.receptance",
)

Handler = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(EXIT_USAGE, f"wheelrail: error: {message}\n")


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, Handler]]:
    """The parser with every command, and the handler of each."""
    p = _Parser(prog="wheelrail", description="FMI co-simulation of railway vehicle-track interaction")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress details (and show tracebacks)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    handlers: dict[str, Handler] = {}
    for module in COMMAND_MODULES:
        handlers.update(importlib.import_module(module).register(sub))
    return p, handlers


def _error(message: object) -> None:
    text = " ".join(str(message).split())  # one line
    print(f"wheelrail: error: {text}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    from ..errors import ScenarioError, WheelrailError

    interrupted: list[int] = []  # the Ctrl-C's that arrived (a closure's state, not a global)

    def on_interrupt(signum: int, frame: object) -> None:
        interrupted.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_interrupt)  # from here on: KeyboardInterrupt
    args = None
    try:
        parser, handlers = build_parser()
        args = parser.parse_args(argv)
        logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                            format="%(levelname)s %(name)s: %(message)s")
        return handlers[args.command](args)
    except SystemExit as exc:  # argparse: --help, or a usage error already printed
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    except KeyboardInterrupt:
        print("wheelrail: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ScenarioError as exc:
        _error(exc)
        return EXIT_USAGE
    except WheelrailError as exc:
        _error(exc)
        return EXIT_FAIL
    except Exception as exc:  # a bug or the machine: one line unless --verbose
        if interrupted:  # the Ctrl-C surfaced as another error: a C extension's import turns it into
            print("wheelrail: interrupted", file=sys.stderr)  # ImportError("initialization failed")
            return EXIT_INTERRUPTED
        if args is not None and args.verbose:
            raise
        _error(f"{type(exc).__name__}: {exc}")
        return EXIT_FAIL


if __name__ == "__main__":
    sys.exit(main())
