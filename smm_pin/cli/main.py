"""Entry point of the ``smm`` command.

Each subcommand lives in its own module ``smm_pin.cli.<name>`` with a
``register(subparsers)`` function that adds its parser and sets ``func``;
``COMMANDS`` lists them in the order ``smm --help`` shows. Bad input
(any :class:`~smm_pin.exceptions.SmmError`, or an argparse error) ends with
exit status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ..exceptions import SmmError

__all__ = ["COMMANDS", "build_parser", "main"]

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


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2."""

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
    try:
        return int(args.func(args) or 0)
    except SmmError as err:
        sys.stderr.write(f"smm {args.command}: error: {err}\n")
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `smm info panda --json | head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        sys.stderr.write(f"smm {args.command}: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
