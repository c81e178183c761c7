"""Entry point of the ``smm`` command.

Each subcommand lives in its own module ``smm_pin.cli.<name>`` with a
``register(subparsers)`` function that adds its parser and sets ``func``;
``COMMANDS`` lists them in the order ``smm --help`` shows. Bad input
(any :class:`~smm_pin.exceptions.SmmError`, or an argparse error) ends with
exit status 2 and one line on stderr, never a traceback.

Start-up is kept short: registering a subcommand imports only argparse code;
each ``run`` imports the methods it needs (``python -X importtime -m smm_pin
info dh5`` shows what a command loads). Negative numbers in exponent form
(``--target -2e-1 0 0.3``, FK output such as ``-2.7e-16``) are values, not
options, in every subcommand (:class:`OneLineParser`).

The environment cannot make a command crash (:func:`sane_streams`): SIGTERM
unwinds like Ctrl-C (locks released, temporaries removed, local clusters
closed; exit status 143); a closed stdout or stderr discards what would be
printed; an output encoding that cannot show a character (``PYTHONIOENCODING=ascii``)
prints it escaped (as a backslash escape); a ``MPLBACKEND`` that is not a Matplotlib backend
is replaced by ``Agg`` (files only) with a note.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import signal
import sys
import threading
from collections.abc import Sequence

from ..exceptions import MemoryBudgetExceeded, SmmError
from .common import check_outputs

__all__ = [
    "COMMANDS",
    "NEGATIVE_NUMBER",
    "OneLineParser",
    "Terminated",
    "build_parser",
    "main",
    "sane_streams",
]

#: Subcommand modules, in help order.
COMMANDS: tuple[str, ...] = (
    "demo",
    "info",
    "sweep",
    "atlas",
    "ca",
    "hybrid",
    "compare",
    "map",
    "path",
    "plan",
    "topology",
    "animate",
    "plot",
    "bench",
)

EXIT_BAD_INPUT = 2
EXIT_TERMINATED = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: unwinds like Ctrl-C, so every cleanup a Ctrl-C runs runs too."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated()


#: Matplotlib backends accepted without importing Matplotlib to ask (CI sets ``Agg``).
_BACKENDS = frozenset({"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"})


def sane_streams() -> list[str]:
    """Make stdout/stderr and Matplotlib's backend safe to use; returns notes to print.

    - a closed stream (``>&-``: Python sets it to None) becomes ``os.devnull``;
    - a stream whose encoding cannot show a character escapes it (``backslashreplace``);
    - a ``MPLBACKEND`` Matplotlib does not know is set to ``Agg`` (smm writes files).
    """
    for name in ("stdout", "stderr"):
        stream = getattr(sys, name)
        if stream is None:
            setattr(sys, name, open(os.devnull, "w", encoding="utf-8"))
        elif hasattr(stream, "reconfigure") and getattr(stream, "errors", "") == "strict":
            try:
                stream.reconfigure(errors="backslashreplace")
            except (ValueError, OSError):  # a stream already closed, or detached
                pass
    notes = []
    backend = os.environ.get("MPLBACKEND")
    if backend and not backend.startswith("module://") and backend.lower() not in _BACKENDS:
        del os.environ["MPLBACKEND"]  # matplotlib refuses a bad one at import: read it without
        from matplotlib import rcsetup

        try:
            rcsetup.validate_backend(backend)
        except ValueError:
            os.environ["MPLBACKEND"] = "Agg"
            notes.append(
                f"smm: note: MPLBACKEND {backend!r} is not a Matplotlib backend; using Agg"
            )
        else:
            os.environ["MPLBACKEND"] = backend
    return notes


#: What reads as a negative number, not an option: ``-1``, ``-.5``, ``-2e-1``, ``-2.7E+16``,
#: ``-inf``, ``-nan`` (argparse's own pattern misses the exponent forms).
NEGATIVE_NUMBER = re.compile(
    r"^-(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|inf|nan)$", re.IGNORECASE
)


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2.

    It also reads every negative number (exponent forms included) as a value.
    """

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        # argparse consults this private pattern to tell "-2e-1" (a value) from an option.
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # type: ignore[override]
        """Print ``smm <cmd>: error: message`` and exit 2."""
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    """The ``smm`` parser with every subcommand registered."""
    from .. import __version__

    parser = OneLineParser(
        prog="smm",
        description="Self-motion manifolds of redundant robots (sweep, atlas, cellular automata).",
    )
    parser.add_argument("--version", action="version", version=f"smm_pin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"{__package__}.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``smm`` with ``argv`` (``sys.argv[1:]`` when None); returns the exit status."""
    notes = sane_streams()
    parser = build_parser()
    args = parser.parse_args(argv)
    args.notes = notes  # deprecation notes, printed after a successful run
    args.options = _options(parser, args.command)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if main_thread else None
    try:
        return _run(args)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


def _options(parser: argparse.ArgumentParser, command: str) -> frozenset[str]:
    """The option strings of subcommand ``command`` (``--n``, ``--seeds``, …)."""
    for action in parser._actions:  # argparse has no public way to reach a subparser
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            return frozenset(action.choices[command]._option_string_actions)
    return frozenset()


def _flag(args: argparse.Namespace, param: str | None) -> str | None:
    """This command's flag for a method parameter: its own alias, ``--param``, or None."""
    if param is None:
        return None
    alias = getattr(args, "param_flags", {}).get(param)
    if alias:
        return alias
    flag = "--" + param.replace("_", "-")
    return flag if flag in getattr(args, "options", ()) else None


def _run(args: argparse.Namespace) -> int:
    try:
        check_outputs(args)  # refuse a device, FIFO, folder or input as output before any work
        code = int(args.func(args) or 0)
        for note in args.notes:
            sys.stderr.write(note + "\n")
        return code
    except MemoryBudgetExceeded as err:  # the hint names this command's flag, or none
        sys.stderr.write(f"smm {args.command}: error: {err.message(_flag(args, err.param))}\n")
        return EXIT_BAD_INPUT
    except SmmError as err:
        sys.stderr.write(f"smm {args.command}: error: {err}\n")
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `smm info panda --json | head`
        sys.stderr.close()
        return 0
    except OSError as err:  # the environment refused a file: one line, not a traceback
        where = f": {err.filename!r}" if getattr(err, "filename", None) else ""
        sys.stderr.write(f"smm {args.command}: error: {err.strerror or err}{where}\n")
        return EXIT_BAD_INPUT
    except Terminated:
        sys.stderr.write(f"smm {args.command}: terminated\n")
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        sys.stderr.write(f"smm {args.command}: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
