"""Options several subcommands share (one definition, one help text), spelled as python-can's tools spell them.

* bus flags: ``-i/--interface``, ``-c/--channel``, ``-b/--bitrate``, ``--fd``,
  ``--data-bitrate``, ``--bus-kwargs key=value`` (as ``can.logger`` and
  ``can.player`` take them), each an override of the ``bus:`` section;
* ``--dbc FILE`` (repeatable, as cantools takes it): a database added to
  ``mapping.databases`` without editing the parameter file;
* ``--config FILE`` and ``--set KEY=VALUE``;
* ``-v``/``--debug``, accepted after the subcommand too;
* ``--loop [N]``: N passes, no N = until stopped.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from auxhil import safeyaml
from auxhil.config import parse_override
from auxhil.errors import ConfigError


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


def add_logging_options(p: argparse.ArgumentParser) -> None:
    """``-v``/``--debug`` on a subcommand (they add to the ones given before it)."""
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks and debug logging")
    p.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS,
                   help="more logging (-v info, -vv debug)")


def add_dbc_option(p: argparse.ArgumentParser) -> None:
    """``--dbc FILE`` (repeatable): a database added to ``mapping.databases``."""
    p.add_argument("--dbc", action="append", default=[], type=Path, metavar="FILE",
                   help="add a database (DBC, KCD, SYM, ARXML) to mapping.databases (repeatable)")


def add_bus_options(p: argparse.ArgumentParser | Any, fd: bool = True) -> None:
    """python-can's bus flags, each an override of the ``bus:`` section."""
    p.add_argument("-i", "--interface", help="python-can interface of the main bus (bus.interface)")
    p.add_argument("-c", "--channel", help="its channel, e.g. vcan0 (bus.channel)")
    p.add_argument("-b", "--bitrate", type=int, help="bit rate, bit/s (bus.bitrate)")
    if fd:
        p.add_argument("--fd", action="store_true", default=None, help="open the bus for CAN FD (bus.fd)")
        p.add_argument("--data-bitrate", type=int, metavar="BITRATE",
                       help="CAN FD data-phase bit rate, bit/s (bus.data_bitrate)")
    p.add_argument("--bus-kwargs", action="append", default=[], metavar="KEY=VALUE",
                   help="a further python-can keyword argument of the interface, value as YAML (bus.kwargs; "
                        "repeatable)")


def add_loop_option(p: argparse.ArgumentParser | Any, what: str) -> None:
    """``--loop [N]``: N passes over ``what``; no N = until stopped (0 means the same)."""
    p.add_argument("--loop", nargs="?", type=int, const=0, default=1, metavar="N",
                   help=f"play {what} N times; without N (or 0): again and again until stopped")


def _bus_kwargs(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    problems = []
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            problems.append(f"--bus-kwargs {item}: expected KEY=VALUE such as receive_own_messages=true, "
                            f"but got {item!r}")
            continue
        try:
            out[key.strip()] = safeyaml.load_text(value, f"--bus-kwargs {item}")
        except ConfigError as err:
            problems.extend(err.problems)
    if problems:
        raise ConfigError(problems)
    return out


def overrides_of(args: argparse.Namespace) -> dict[str, Any]:
    """The dotted overrides ``--set`` and the bus flags stand for (``--dbc``: :func:`apply_dbc`)."""
    overrides: dict[str, Any] = dict(parse_override(s) for s in getattr(args, "set", []))
    for flag, key in (("interface", "bus.interface"), ("channel", "bus.channel"), ("bitrate", "bus.bitrate"),
                      ("fd", "bus.fd"), ("data_bitrate", "bus.data_bitrate")):
        value = getattr(args, flag, None)
        if value is not None:
            overrides[key] = str(value) if flag in ("interface", "channel") else value
    kwargs = _bus_kwargs(getattr(args, "bus_kwargs", []))
    if kwargs:
        overrides["bus.kwargs"] = kwargs
    return overrides


def load_with_options(args: argparse.Namespace, path: Path | None = None) -> Any:
    """The parameter file (``path``, else ``--config``, else the shipped one) with every shared option applied."""
    from auxhil.config import load_config

    base = load_config(path if path is not None else getattr(args, "config", None), overrides_of(args))
    return apply_dbc(args, base)


def apply_dbc(args: argparse.Namespace, config: Any) -> Any:
    """``config`` with the ``--dbc`` files appended to its ``mapping.databases`` (unchanged without any)."""
    dbc = getattr(args, "dbc", [])
    if not dbc:
        return config
    from auxhil.bus.resolve import base_dir_of

    base = base_dir_of(config.source)
    own = [str((base / d).resolve()) if not Path(d).is_absolute() else d
           for d in config.raw.get("mapping", {}).get("databases", [])]
    return config.with_overrides({"mapping.databases": [*own, *(str(Path(d).resolve()) for d in dbc)]})
