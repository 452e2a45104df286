"""The options of the benchmarks that run a job in two trees: ``--old``, ``--new``, ``--set``, ``--old-set``.

``--like-for-like`` gives the newer tree the work of the pre-refactor code ``6d85dd9``: the physics
added since switched off (the compressor's valve losses and blow-by, the alternator's losses,
thermal network and field saturation), no E2E, the LIN frames in their DBC form (sent cyclically,
as ``6d85dd9`` sends them, instead of the LDF's schedule, whose master also sends the status
frame's header) and without the message the E2E layout added (``SIM_LoadTorques``: two torques
that ``6d85dd9`` sends in ``SIM_Torques``).  Both trees then put the same 790 frames a second on
the bus in ``auxhil bench``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

import yaml

#: the physics and the protection the pre-refactor code lacks, switched off
PHYSICS_OFF = [
    "alternator.losses=null", "alternator.thermal=null", "alternator.field_saturation_current_a=null",
    "compressor.valve_loss_coefficient=0", "compressor.piston_clearance_m=0", "mapping.e2e={}",
]


def add_tree_options(parser: argparse.ArgumentParser) -> None:
    """``--old DIR`` (required), ``--new DIR`` and the two trees' parameter overrides."""
    parser.add_argument("--old", required=True, help="the older tree (its auxhil/ on PYTHONPATH)")
    parser.add_argument("--new", help="the newer tree (default: the one this script's venv installs)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="parameter override for the new tree only (repeatable): what a feature costs")
    parser.add_argument("--old-set", action="append", default=[], metavar="KEY=VALUE",
                        help="parameter override for the old tree only (repeatable)")
    parser.add_argument("--like-for-like", action="store_true",
                        help="the new tree does the old one's work (the module notes); before the --set overrides")


def like_for_like(tree: str | None) -> list[str]:
    """The overrides that give ``tree`` (None: the repository's) the work of ``6d85dd9`` (the module notes)."""
    root = Path(tree) if tree else Path(__file__).resolve().parent.parent
    mapping: dict[str, Any] = yaml.safe_load((root / "config" / "default.yaml").read_text(encoding="utf-8"))["mapping"]
    outputs = {("LIN_AltStatus" if name == "AltStatus" else name): spec
               for name, spec in mapping["outputs"].items() if name != "SIM_LoadTorques"}
    lin_inputs = [f"mapping.inputs.{name}.message=LIN_AltControl"
                  for name, spec in mapping["inputs"].items() if spec["message"] == "AltControl"]
    return [*PHYSICS_OFF, "mapping.lin=null", "mapping.databases=[../dbc/auxhil.dbc, ../dbc/auxhil_lin.dbc]",
            *lin_inputs, "mapping.outputs=" + json.dumps(outputs, separators=(",", ":"))]


def trees(args: argparse.Namespace) -> dict[str, tuple[str | None, list[str]]]:
    """``{"old": (path, overrides), "new": (path or None for this venv's tree, overrides)}``."""
    new = str(Path(args.new).resolve()) if args.new else None
    sets = [*like_for_like(new), *args.set] if args.like_for_like else args.set
    return {"old": (str(Path(args.old).resolve()), args.old_set), "new": (new, sets)}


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
