"""``auxhil run``: the HiL daemon (docs/daemon.md).

With no arguments: the shipped parameter file on python-can's ``virtual``
bus, the built-in ECU emulator playing ``config/scenarios/drive_cycle.yaml``
in a loop, a one-line status on stderr every second, until Ctrl-C/SIGTERM.

The built-in ECU runs by default only on the ``virtual`` interface (on a
real or vcan bus the ECU is somebody else); ``--scenario`` turns it on for
any interface, ``--no-ecu`` turns it off.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from auxhil.cli.options import add_bus_options, add_config_options, add_dbc_option, load_with_options, overrides_of
from auxhil.config import DEFAULT_CONFIG
from auxhil.errors import AuxhilError, ConfigError
from auxhil.runtime.busparams import BusParams
from auxhil.scenario import bundled_scenario, load_scenario

if TYPE_CHECKING:
    from auxhil.runtime.control import ControlOptions

LOG = logging.getLogger(__name__)

#: the drive cycle the built-in ECU plays when no scenario is given
DRIVE_CYCLE = bundled_scenario("drive_cycle.yaml")


def add_bus_arguments(p: argparse.ArgumentParser) -> None:
    """``--config``, ``--set``, ``--dbc`` and python-can's bus flags (shared with ``auxhil ecu``)."""
    add_bus_options(p)
    add_config_options(p)
    add_dbc_option(p)


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run",
        help="the real-time HiL daemon (default: virtual bus with the built-in ECU emulator)",
        description=(
            "Serve an ECU over CAN: decode its commands, step the device models every frame, send "
            "torques, currents and status. Without arguments: virtual bus plus the built-in ECU "
            "emulator playing the bundled drive cycle. Stop with Ctrl-C or SIGTERM; SIGHUP reloads "
            "the parameter file."
        ),
    )
    add_bus_arguments(p)
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (default: run until stopped)")
    p.add_argument(
        "--record", type=Path, metavar="LOG", help="record every received and sent frame (.asc, .blf, .log, ...)"
    )
    p.add_argument("--record-max-bytes", type=int, metavar="N", help="rotate the record at about N bytes")
    p.add_argument("--scenario", type=Path, help=f"scenario for the built-in ECU (default: {DRIVE_CYCLE.name})")
    p.add_argument("--no-ecu", action="store_true", help="no built-in ECU emulator (a real or separate ECU talks)")
    p.add_argument("--ecu-once", action="store_true", help="play the ECU scenario once, then hold silence")
    p.add_argument("--quiet", action="store_true", help="no live status line on stderr")
    g = p.add_argument_group("control server (docs/control.md)")
    g.add_argument("--control", metavar="[HOST:]PORT",
                   help="serve the control API and dashboard (HOST default 127.0.0.1; PORT 0 picks a free one)")
    g.add_argument("--control-token-file", type=Path, metavar="F", help="read the token from F instead of a random one")
    g.add_argument("--control-allow-remote", action="store_true", help="permit binding a non-loopback address")
    g.add_argument("--control-allow-host", action="append", default=[], metavar="NAME",
                   help="a further host name clients may use (repeatable)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    # lazily: the daemon brings python-can and cantools, which the other subcommands' start-up does not need
    from auxhil.runtime.daemon import Daemon

    if args.duration is not None and not args.duration > 0:
        raise ConfigError([f"--duration: expected a number of seconds > 0, but got {args.duration!r}"])
    if args.scenario is not None and args.no_ecu:
        raise ConfigError(["--scenario: expected no --no-ecu with it, but got both"])
    control = _control_options(args)
    ov = overrides_of(args)
    config = load_with_options(args)
    if args.dbc:  # a SIGHUP reload keeps the added databases
        ov["mapping.databases"] = list(config.raw["mapping"]["databases"])
    bus = config.section("bus", BusParams)
    scenario = None
    if not args.no_ecu and (args.scenario is not None or bus.interface == "virtual"):
        scenario = load_scenario(args.scenario or DRIVE_CYCLE)
    daemon = Daemon(
        config,
        config_path=args.config if args.config is not None else DEFAULT_CONFIG,
        overrides=ov,
        ecu=scenario,
        ecu_loop=not args.ecu_once,
        record=args.record,
        record_max_bytes=args.record_max_bytes,
        duration_s=args.duration,
        status_stream=None if args.quiet else sys.stderr,
        summary_stream=sys.stderr,
        control=control,
    )
    try:
        result = daemon.run()
    except AuxhilError:
        daemon.close()
        raise
    if result.stop_reason == "overrun":
        sys.stderr.write("error: a frame overran and runtime.overrun_policy is 'stop'\n")
        return 1
    return 0


def _control_options(args: argparse.Namespace) -> ControlOptions | None:
    """The ``--control*`` flags as options for the daemon (None without ``--control``)."""
    # lazily: the control plane is imported with the daemon; every other subcommand's parser does without it
    from auxhil.runtime.control import ControlOptions, parse_address

    if args.control is None:
        if args.control_token_file or args.control_allow_remote or args.control_allow_host:
            raise ConfigError(["--control-*: expected --control [HOST:]PORT with them, but got no --control"])
        return None
    host, port = parse_address(args.control)
    return ControlOptions(
        host=host,
        port=port,
        token_file=args.control_token_file,
        allow_remote=args.control_allow_remote,
        allow_hosts=tuple(args.control_allow_host),
    )
