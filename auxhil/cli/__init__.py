"""The ``auxhil`` command: one module per subcommand (cantools style).

Each subcommand module has ``add_subparser(subparsers)`` which registers the
subcommand and sets ``func`` (``args -> int``) as its default.  Exit codes:
0 success, 1 refused input (``error: ...`` on stderr, no traceback unless
``--debug``), 2 usage error (argparse's own).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from auxhil import __version__
from auxhil.cli.options import add_logging_options
from auxhil.compiled import build_name
from auxhil.errors import AuxhilError

LOG = logging.getLogger(__name__)

#: subcommand modules under ``auxhil.cli``, in ``--help`` order
SUBCOMMANDS: tuple[str, ...] = (
    "simulate",
    "check",
    "refrigerant_fit",
    "run",
    "ecu",
    "bench",
    "replay",
    "validate",
    "fmu",
    "ctl",
    "fit",
    "batch",
    "scenarios",
    "faults",
)


#: the options before a subcommand that take no value (a subcommand is looked for after them)
_GLOBAL_FLAGS = frozenset({"--debug", "-v", "--verbose", "-vv", "-vvv"})


def chosen_subcommand(argv: Sequence[str]) -> str | None:
    """The module of the subcommand ``argv`` names (after the global flags), or None.

    ``main`` then builds that subcommand's parser alone: the others' modules (and what they import,
    e.g. the FMU exporter) are not a start-up's cost.  Without one (``--help``, a misspelt name) the
    whole parser is built, which lists them all.
    """
    for arg in argv:
        if arg in _GLOBAL_FLAGS:
            continue
        module = arg.replace("-", "_")
        return module if module in SUBCOMMANDS else None
    return None


class _Version(argparse.Action):
    """``--version``: the version and the build (pure Python or the plant compiled), looked up when asked."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS,
                 default: str = argparse.SUPPRESS, help: str = "show the version and the build, and exit") -> None:
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: object,
                 option_string: str | None = None) -> None:
        sys.stdout.write(f"auxhil {__version__} ({build_name()})\n")  # on stdout, as argparse's own version action
        parser.exit()


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``auxhil`` parser: every subcommand, or ``only`` that one (a module of :data:`SUBCOMMANDS`)."""
    parser = argparse.ArgumentParser(
        prog="auxhil",
        description="HiL simulator of an engine's belt-driven auxiliary devices.",
    )
    parser.add_argument("--version", action=_Version)
    parser.add_argument("--debug", action="store_true", help="show tracebacks and debug logging")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more logging (-v info, -vv debug)"
    )
    subparsers = parser.add_subparsers(title="subcommands", dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in (only,) if only else SUBCOMMANDS:
        module = importlib.import_module(f"auxhil.cli.{name}")
        module.add_subparser(subparsers)
    for sub in subparsers.choices.values():  # -v and --debug after the subcommand too
        add_logging_options(sub)
    return parser


def _configure_logging(verbose: int, debug: bool) -> None:
    level = logging.WARNING
    if verbose == 1:
        level = logging.INFO
    elif verbose >= 2 or debug:
        level = logging.DEBUG
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s", stream=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser(chosen_subcommand(sys.argv[1:] if argv is None else argv))
    args = parser.parse_args(argv)
    _configure_logging(args.verbose, args.debug)
    try:
        code: int = args.func(args)
    except AuxhilError as err:
        if args.debug:
            raise
        sys.stderr.write(f"error: {err}\n")
        return 1
    except KeyboardInterrupt:
        return 130
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
