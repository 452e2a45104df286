"""The options of the benchmarks that run a job in two trees: ``--old``, ``--new``, ``--set``, ``--old-set``."""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def add_tree_options(parser: argparse.ArgumentParser) -> None:
    """``--old DIR`` (required), ``--new DIR`` and the two trees' parameter overrides."""
    parser.add_argument("--old", required=True, help="the older tree (its auxhil/ on PYTHONPATH)")
    parser.add_argument("--new", help="the newer tree (default: the one this script's venv installs)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="parameter override for the new tree only (repeatable): what a feature costs")
    parser.add_argument("--old-set", action="append", default=[], metavar="KEY=VALUE",
                        help="parameter override for the old tree only (repeatable)")


def trees(args: argparse.Namespace) -> dict[str, tuple[str | None, list[str]]]:
    """``{"old": (path, overrides), "new": (path or None for this venv's tree, overrides)}``."""
    return {"old": (str(Path(args.old).resolve()), args.old_set),
            "new": (str(Path(args.new).resolve()) if args.new else None, args.set)}


def tree_env(tree: str | None, bytecode: bool = False) -> dict[str, str]:
    """The environment of a process of ``tree`` (None: this venv's); ``bytecode`` lets it write its .pyc."""
    env = dict(os.environ)
    if bytecode:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    if tree:
        env["PYTHONPATH"] = tree
    else:
        env.pop("PYTHONPATH", None)
    return env
