"""``auxhil replay LOG...``: recorded ECU traffic through the simulator, offline or onto a bus.

Offline (default): deterministic, as fast as the machine allows; ``--out``
writes a log with the input frames and the simulator's frames, ``--csv``
``signals.csv``.  Several logs or a folder: in parallel on every core, one
output per input (``--out`` and ``--csv`` are then folders).

``--realtime``: plays the logs onto a bus at their original pace while a
daemon serves it (``canplayer`` style).
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import time
from pathlib import Path
from typing import Any

from auxhil.cli.files import check_readable
from auxhil.cli.options import add_bus_options, add_config_options, add_dbc_option, add_loop_option, load_with_options
from auxhil.errors import AuxhilError, BusError, ConfigError, LogError

LOG = logging.getLogger(__name__)


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "replay",
        help="run recorded ECU traffic through the simulator (offline or onto a bus)",
        description="Replay bus logs (any format python-can reads) through the simulator.",
    )
    p.add_argument("logs", type=Path, nargs="+", metavar="LOG", help="log files or folders of logs")
    add_config_options(p)
    add_dbc_option(p)
    p.add_argument("--out", type=Path, help="output log (format by extension); a folder for several logs")
    p.add_argument("--out-format", metavar="SUFFIX", help="with several logs: output format such as .blf "
                   "(default: each input's own)")
    p.add_argument("--csv", type=Path, dest="csv_dir", help="folder for signals.csv (one subfolder per log)")
    p.add_argument("--every", type=int, default=1, metavar="N", help="keep every N-th step in the CSV")
    p.add_argument("--fidelity", choices=("hil", "mil"), default="hil", help="plant fidelity (default hil)")
    p.add_argument("--skip-bad", action="store_true", help="skip bad records (counted) instead of stopping")
    p.add_argument("--jobs", type=int, metavar="N", help="parallel processes for several logs (default: all cores)")
    p.add_argument("--faults", type=Path, metavar="FILE",
                   help="a fault schedule: a YAML list as a scenario's faults: (or a scenario file)")
    p.add_argument("--fault", action="append", default=[], metavar="NAME@AT_S[,until_s=S][,ARG=VALUE]",
                   help="one scheduled fault (repeatable), e.g. belt.break@2.0 or "
                        "alternator.diode_open@1,until_s=2,diode=2; bus.* faults need --out")
    p.add_argument("--channel-role", action="append", default=[], metavar="CH=ROLE",
                   help="frames of log channel CH go to bus role ROLE (main or lin); default: by id")
    rt = p.add_argument_group("real time (--realtime)")
    rt.add_argument("--realtime", action="store_true", help="play the logs onto a bus at their original pace")
    add_bus_options(rt)
    rt.add_argument("--start", choices=("now", "offset"), default="now",
                    help="first frame at once, or at its original offset from the measurement start")
    add_loop_option(rt, "the logs")
    rt.add_argument("--map-channel", action="append", default=[], metavar="CH=CHANNEL",
                    help="frames of log channel CH go to bus channel CHANNEL")
    rt.add_argument("--max-gap", type=float, default=1.0, metavar="S",
                    help="shorten gaps between frames longer than S seconds to S (default 1)")
    p.set_defaults(func=_run)


def _pairs(items: list[str], flag: str) -> dict[str, str]:
    out: dict[str, str] = {}
    problems = []
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            problems.append(f"{flag} {item}: expected CH=VALUE, but got {item!r}")
        else:
            out[key] = value
    if problems:
        raise ConfigError(problems)
    return out


def _run(args: argparse.Namespace) -> int:
    from auxhil.replay import log_files
    from auxhil.replayfaults import fault_schedule

    config = load_with_options(args)
    schedule = fault_schedule(args.faults, args.fault)
    if schedule and args.realtime:
        raise ConfigError(["--faults/--fault: expected an offline replay, but got --realtime (the daemon "
                           "sends the frames there: inject faults into it with auxhil ctl fault)"])
    args.schedule = schedule
    logs = log_files(args.logs)
    if not logs:
        raise LogError(f"{', '.join(map(str, args.logs))}: expected log files, but found none")
    missing = [str(p) for p in logs if not p.is_file()]
    if missing:
        raise LogError(f"{', '.join(missing)}: expected log files, but they do not exist")
    check_readable(logs)
    if args.realtime:
        return _realtime(args, config, logs)
    return _offline(args, config, logs)


def _offline(args: argparse.Namespace, config: Any, logs: list[Path]) -> int:
    from auxhil.replay import output_paths, replay_many
    from auxhil.replayfaults import check_schedule

    channel_roles = _pairs(args.channel_role, "--channel-role")
    bad_roles = [f"--channel-role {k}={v}: expected role main or lin, but got {v!r}"
                 for k, v in channel_roles.items() if v not in ("main", "lin")]
    if bad_roles:
        raise ConfigError(bad_roles)
    if len(logs) > 1 and args.out is not None and args.out.suffix:
        raise ConfigError([f"--out {args.out}: expected a folder for {len(logs)} logs, but got a file name"])
    outputs = output_paths(logs, args.out, args.csv_dir, args.out_format)
    check_schedule(args.schedule, config, args.fidelity, frames=args.out is not None)
    start = time.perf_counter()
    results = replay_many(
        logs, config, outputs, jobs=args.jobs, fidelity=args.fidelity, skip_bad=args.skip_bad, every=args.every,
        channel_roles=channel_roles, faults=args.schedule,
    )
    wall = time.perf_counter() - start
    failed = 0
    simulated = 0.0
    for res in results:
        if isinstance(res, AuxhilError):
            failed += 1
            sys.stderr.write(f"error: {res}\n")
            continue
        simulated += res.duration_s
        c = res.counters
        line = (f"{res.path}: {res.frames} frames ({c.accepted} commands, {c.unknown_id} other ids, "
                f"{c.error_frames} error, {c.fd_frames} FD ({c.fd_on_classic} FD for classic messages), "
                f"{c.remote} remote, {c.wrong_length} wrong length), "
                f"{res.steps} steps = {res.duration_s:.3f} s simulated")
        if res.skipped:
            line += f", skipped {res.skipped} bad records"
        sys.stdout.write(line + "\n")
        for issue in res.issues[:20]:
            sys.stdout.write(f"  skipped: {issue}\n")
        if len(res.issues) > 20:
            sys.stdout.write(f"  ... and {len(res.issues) - 20} more\n")
        for what in (res.out, res.csv):
            if what is not None:
                sys.stdout.write(f"  wrote {what}\n")
        for event in res.events:
            sys.stdout.write(f"  {event.kind} {event.fault} ({event.id}) at tick {event.tick} "
                             f"({event.time_s:.4f} s)\n")
    if wall > 0 and simulated > 0:
        sys.stdout.write(f"{len(results) - failed} of {len(results)} logs, {simulated:.1f} s simulated in "
                         f"{wall:.2f} s ({simulated / wall:.1f} x real time)\n")
    return 1 if failed else 0


def _realtime(args: argparse.Namespace, config: Any, logs: list[Path]) -> int:
    import can

    from auxhil.replay import RealtimePlayer
    from auxhil.runtime.busparams import BusParams
    from auxhil.runtime.clock import MonotonicClock

    bus_params = config.section("bus", BusParams)  # the bus flags are overrides of it
    interface = bus_params.interface
    channel = bus_params.channel
    mapping = _pairs(args.map_channel, "--map-channel")
    buses: dict[str, can.BusABC] = {}
    try:
        for name, ch in [("default", channel), *((c, c) for c in sorted(set(mapping.values())))]:
            kwargs = bus_params.open_kwargs(interface, ch)
            try:
                buses[name] = can.Bus(**kwargs)
            except (can.CanError, OSError, ValueError, ImportError) as err:
                raise BusError(f"--channel {ch}: expected to open python-can interface {interface!r}, "
                               f"but got {type(err).__name__}: {err}") from err
        player = RealtimePlayer(
            logs, buses, MonotonicClock(), start=args.start, loops=args.loop, channel_map=mapping,
            max_gap_s=args.max_gap, skip_bad=args.skip_bad,
        )
        previous = signal.signal(signal.SIGTERM, lambda *_: player.stop())
        try:
            stats = player.run()
        except KeyboardInterrupt:
            stats = player.stats
        finally:
            signal.signal(signal.SIGTERM, previous)
    finally:
        for bus in buses.values():
            bus.shutdown()
    sys.stdout.write(f"played {stats.sent} frames in {stats.passes} pass(es) on {interface}:{channel}; "
                     f"{stats.failed} failed sends, {stats.late} late, {stats.gaps_shortened} gaps shortened\n")
    return 0
