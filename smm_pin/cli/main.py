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
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Sequence

from ..exceptions import SmmError
from .common import check_outputs

__all__ = ["COMMANDS", "NEGATIVE_NUMBER", "OneLineParser", "build_parser", "main"]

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
    "animate",
    "plot",
    "bench",
)

EXIT_BAD_INPUT = 2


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
    parser = build_parser()
    args = parser.parse_args(argv)
    args.notes = []  # deprecation notes, printed after a successful run
    try:
        check_outputs(args)  # refuse a device, FIFO, folder or input as output before any work
        code = int(args.func(args) or 0)
        for note in args.notes:
            sys.stderr.write(note + "\n")
        return code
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
    except KeyboardInterrupt:
        sys.stderr.write(f"smm {args.command}: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
