"""Options several subcommands share (one definition, one help text)."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_set_option(p: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` (repeatable): a dotted parameter override."""
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="parameter override by dotted key, e.g. pump.vanes=12 (repeatable)",
    )


def add_config_options(p: argparse.ArgumentParser) -> None:
    """``--config FILE`` and ``--set KEY=VALUE``."""
    p.add_argument("--config", type=Path, help="parameter file (default: the shipped config/default.yaml)")
    add_set_option(p)
