"""``auxhil check CONFIG``: validate a parameter file; "ok" or every problem."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from auxhil.config import load_config

LOG = logging.getLogger(__name__)


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "check",
        help="validate a parameter file (and its bus mapping)",
        description="Check a parameter file: every key, type and range; say ok or list every problem.",
    )
    p.add_argument("config", type=Path, nargs="?", help="parameter file (default: the shipped one)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="parameter override")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    config = load_config(args.config, args.set)
    sys.stdout.write(f"{config.source}: ok\n")
    return 0
