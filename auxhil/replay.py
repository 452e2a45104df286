"""Replaying recorded bus logs through the simulator.

Offline (:func:`replay_log`): the log's frames are decoded through the
mapping and the plant is stepped on the frame grid of simulated time that
follows the log's timestamps: tick ``k`` is log time ``t0 + k h`` (``t0`` the
first frame's timestamp, ``h`` the plant step); before stepping tick ``k``
every frame stamped before ``t0 + (k + 1/2) h`` is fed (each frame goes to its
nearest tick), so a frame is seen at most half a frame before or after it was
sent.  Gaps cost no waiting (the plant steps through them as fast as it goes
and the inputs time out as they would on a bus).
Nothing depends on the wall clock, so the same log gives byte-identical
outputs:

* ``out``: a log (format by extension) with every input frame as read and
  the simulator's frames at their cycle times, stamped in log time;
* ``csv_dir``: ``signals.csv`` as ``auxhil simulate`` writes it (``time_s``
  from the log's first frame), and ``events.jsonl`` with every fault applied
  or cleared (``faults``: a scenario's schedule, see :mod:`auxhil.replayfaults`).

:func:`replay_many` runs several logs in parallel processes (one output per
input).  :class:`RealtimePlayer` plays logs onto a bus at their original
pace for a running daemon (``auxhil replay --realtime``), on absolute
deadlines, with looping, channel remapping and long gaps shortened.
"""

from __future__ import annotations

import gzip
import io
import logging
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from itertools import chain
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import can
from can.io.asc import ASCWriter
from can.io.player import MESSAGE_READERS

from auxhil.bus.codec import Codec, CodecCounters, SimStatus
from auxhil.bus.layout import frame_key
from auxhil.config import Config, config_from_data
from auxhil.errors import LogError, MissingExtraError
from auxhil.faults.schedule import ScheduledFault
from auxhil.faults.session import FaultEvent
from auxhil.lazyimport import lazy
from auxhil.lazynumpy import np
from auxhil.logread import LogSource, log_suffix
from auxhil.plant.base import Fidelity
from auxhil.plant.plant import Plant, build_plant
from auxhil.replayfaults import FaultRun
from auxhil.simulate import csv_text

if TYPE_CHECKING:
    import multiprocessing
else:  # executed when a replay takes worker processes (``jobs``): one log's replay does not pay its import
    multiprocessing = lazy("multiprocessing")

LOG = logging.getLogger(__name__)

#: a frame stamped up to this share of a frame after a tick belongs to it: frames go to the
#: nearest tick, so that the jitter with which a sender's frames of one cycle are stamped (a few
#: microseconds to a fraction of a frame after the deadline) does not push some of them one frame late
TICK_SLACK_FRAMES = 0.5
_CSV_CHUNK = 4096


@dataclass
class ReplayResult:
    """What one offline replay did."""

    #: the log replayed
    path: Path
    #: frames read from it
    frames: int = 0
    #: plant steps taken
    steps: int = 0
    #: simulated time covered, s
    duration_s: float = 0.0
    #: log timestamp of tick 0, s
    t0: float = 0.0
    #: bad records skipped (``skip_bad``)
    skipped: int = 0
    #: where and why, per skipped record
    issues: list[str] = field(default_factory=list)
    #: the codec's receive counters
    counters: CodecCounters = field(default_factory=CodecCounters)
    #: output log written, if any
    out: Path | None = None
    #: signals.csv written, if any
    csv: Path | None = None
    #: output names (columns of :attr:`data`)
    columns: tuple[str, ...] = ()
    #: kept rows (``keep=True``), one per ``every`` steps
    data: np.ndarray | None = None
    #: every fault applied or cleared, in order
    events: tuple[FaultEvent, ...] = ()

    def column(self, name: str) -> np.ndarray:
        if self.data is None:
            raise ValueError("expected a replay run with keep=True")
        return self.data[:, self.columns.index(name)]


class _CsvStream:
    """``signals.csv`` written row chunk by row chunk, in :func:`auxhil.simulate.write_csv`'s format."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._fh: IO[str] = path.open("w", encoding="utf-8", newline="\n")
        self._fh.write(",".join(columns) + "\n")
        self._rows: list[list[float]] = []
        self._columns = len(columns)

    def add(self, row: list[float]) -> None:
        self._rows.append(row)
        if len(self._rows) >= _CSV_CHUNK:
            self._flush()

    def _flush(self) -> None:
        if self._rows:
            # formatted without numpy: a replay's start-up uses none
            self._fh.write(csv_text(tuple(map(float, chain.from_iterable(self._rows))), self._columns))
            self._rows.clear()

    def close(self) -> None:
        self._flush()
        self._fh.close()


class DatedASCWriter(ASCWriter):
    """python-can's :class:`~can.ASCWriter` with the measurement's start date in its header.

    The stock writer stamps its ``date`` line with the wall clock when the
    file is opened, and its ``Begin Triggerblock`` line with the first
    frame's timestamp (1970 for a log with relative timestamps): a replay's
    output would differ from run to run.  This one writes ``start_s`` (Unix
    time) in both.
    """

    #: the underlying binary file when ``file`` is a text wrapper around a gzip stream (closed by the caller)
    raw_file: IO[bytes] | None = None

    def __init__(self, file: Any, start_s: float, **kwargs: Any) -> None:
        self._start = datetime.fromtimestamp(max(0.0, start_s))
        super().__init__(file, **kwargs)

    def _format_header_datetime(self, dt: datetime) -> str:
        return super()._format_header_datetime(self._start)


def open_log_writer(path: Path, start_s: float) -> Any:
    """A python-can writer for ``path`` (format by extension); ASC files (``.asc.gz`` too) carry ``start_s``.

    A ``.gz`` is written without a modification time in its header, so that
    the same input gives the same bytes.
    """
    if log_suffix(path) != ".asc":
        return can.Logger(str(path))
    if path.suffix.lower() != ".gz":
        return DatedASCWriter(str(path), start_s)
    raw = path.open("wb")
    text = io.TextIOWrapper(gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0), encoding="utf-8")
    writer = DatedASCWriter(text, start_s)
    writer.raw_file = raw  # closed after the gzip stream (see _LogOut.close)
    return writer


class _LogOut:
    """The output log, opened at its first frame with the input's start date (determinism)."""

    def __init__(self, path: Path, start_of: Callable[[], float | None]) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._start_of = start_of
        self._writer: Any = None
        self._opened = False

    def _open(self, first: can.Message) -> None:
        self._opened = True
        start = self._start_of()
        try:
            self._writer = open_log_writer(self.path, first.timestamp if start is None else start)
        except (ImportError, NotImplementedError) as err:  # python-can's MF4Writer without asammdf
            raise MissingExtraError("asammdf", "mf4") from err
        except (OSError, ValueError) as err:
            raise LogError(
                f"{self.path}: expected a writable log of a format python-can writes, but got {err}"
            ) from err

    def write(self, msg: can.Message) -> None:
        if not self._opened:
            self._open(msg)
        self._writer.on_message_received(msg)

    def close(self) -> None:
        if not self._opened:
            self._open(can.Message(timestamp=0.0))  # an empty log: still a file of its format
        writer = self._writer
        if writer is None:  # it could not be opened (the error is on its way up)
            return
        writer.stop()
        raw = getattr(writer, "raw_file", None)
        if raw is not None:
            raw.close()


def replay_log(
    path: str | Path,
    config: Config,
    *,
    fidelity: Fidelity = "hil",
    out: str | Path | None = None,
    csv_dir: str | Path | None = None,
    skip_bad: bool = False,
    every: int = 1,
    channel_roles: Mapping[str, str] | None = None,
    keep: bool = False,
    include_inputs: bool = True,
    on_frame: Callable[[can.Message, float], None] | None = None,
    faults: Sequence[ScheduledFault] = (),
    plant: Plant | None = None,
    codec: Codec | None = None,
) -> ReplayResult:
    """Replay one log offline; see the module doc.

    ``plant``: a plant built from ``config`` at ``fidelity`` and kept between replays (a batch
    worker's): it is reset to ``t = 0`` first.  ``codec``: one built from ``config`` for that
    plant's outputs and never fed (its decoder holds the log's last values).  Without them both are
    built here.

    ``channel_roles`` maps a log channel (as text, e.g. ``"0"``) to a bus role;
    frames of other channels go to the role whose mapping subscribes their id.
    ``on_frame(frame, t)`` sees every frame read with its time since the first
    (``auxhil validate`` takes the measured signals from it).  ``faults`` are played
    on the plant and, with ``out``, on the simulator's frames.
    """
    if every < 1:
        raise LogError(f"--every: expected an integer >= 1, but got {every!r}")
    source = LogSource(path, skip_bad=skip_bad)
    plant, codec = _plant_and_codec(config, fidelity, plant, codec)
    h = plant.h
    columns = plant.output_names
    result = ReplayResult(path=Path(path), columns=columns)
    role_of = _role_lookup(codec, channel_roles or {})
    fault_run = FaultRun(plant, codec, faults, frames=out is not None)  # builds nothing without faults
    step = fault_run.wrap(plant.step)  # plant.step itself without faults
    writer = _LogOut(Path(out), lambda: source.start_s) if out is not None else None
    csv = _CsvStream(Path(csv_dir) / "signals.csv", columns) if csv_dir is not None else None
    kept: list[list[float]] = []
    status = SimStatus()
    it: Iterator[can.Message] = iter(source)
    try:
        pending = next(it, None)
        if pending is None:
            raise LogError(f"{source.path}: expected CAN frames, but the log holds none")
        t0 = pending.timestamp
        result.t0 = t0
        channel = pending.channel  # the simulator's frames go on the bus of the log's first frame
        tick = 0
        feed = codec.feed
        inputs = codec.inputs
        last_in = t0
        while pending is not None:
            limit = t0 + (tick + TICK_SLACK_FRAMES) * h
            while pending is not None and pending.timestamp <= limit:
                ts = pending.timestamp
                last_in = max(last_in, ts)
                feed(pending, ts - t0, role_of(pending))
                if on_frame is not None:
                    on_frame(pending, ts - t0)
                if writer is not None and include_inputs:
                    writer.write(pending)
                pending = next(it, None)
            t = tick * h
            y = step(inputs(t))
            if writer is not None:
                # stamped at the tick, or at the slack-late input frame just written (time order);
                # sent by the simulator (Tx) on the channel of the log's bus
                for _role, msg in codec.frames_due(tick, h, y, status, timestamp=max(t0 + t, last_in)):
                    msg.is_rx = False
                    msg.channel = channel
                    writer.write(msg)
            if tick % every == 0 and (csv is not None or keep):
                row = [y[c] for c in columns]
                if csv is not None:
                    csv.add(row)
                if keep:
                    kept.append(row)
            tick += 1
        result.steps = tick
        result.duration_s = tick * h
    finally:
        if writer is not None:
            writer.close()
            result.out = writer.path
        if csv is not None:
            csv.close()
            result.csv = csv.path
        result.events = fault_run.finish(csv_dir)
    result.frames = source.frames
    result.skipped = source.skipped
    result.issues = list(source.issues)
    result.counters = codec.counters
    if keep:
        result.data = np.asarray(kept, dtype=float).reshape(-1, len(columns))
    LOG.info(
        "%s: %d frames, %d steps (%.3f s), %d skipped; %s",
        source.path, result.frames, result.steps, result.duration_s, result.skipped, codec.log_summary(),
    )
    return result


def _plant_and_codec(config: Config, fidelity: Fidelity, plant: Plant | None, codec: Codec | None
                     ) -> tuple[Plant, Codec]:
    """The replay's plant (a kept one reset to ``t = 0``) and codec, built from ``config`` where not given."""
    if plant is None:
        plant = build_plant(config, fidelity)
    else:
        plant.reset()
    return plant, codec if codec is not None else Codec.from_config(config, plant.output_names)


def _role_lookup(codec: Codec, channel_roles: Mapping[str, str]) -> Callable[[can.Message], str]:
    """A frame's bus role: by its channel when mapped, else the role that subscribes its id (main first)."""
    by_key: dict[int, str] = {}
    for rx in codec.command_messages:
        if by_key.get(rx.key) != "main":
            by_key[rx.key] = rx.role
    if codec.lin is not None:  # the LIN headers and node-configuration requests the simulator answers
        for f in codec.receive_filters(codec.lin.role):
            by_key.setdefault(frame_key(int(f["can_id"]), bool(f["extended"])), codec.lin.role)
    roles = dict(channel_roles)
    if not roles:  # the common case, once per frame: frame_key written out

        def role_by_id(msg: can.Message) -> str:
            return by_key.get((msg.arbitration_id << 1) | (1 if msg.is_extended_id else 0), "main")

        return role_by_id

    def role_of(msg: can.Message) -> str:
        r = lookup_channel(roles, msg.channel)
        if r is not None:
            return r
        return by_key.get(frame_key(msg.arbitration_id, msg.is_extended_id), "main")

    return role_of


def lookup_channel(table: Mapping[str, str], channel: Any) -> str | None:
    """``table[channel]`` where a key matches the channel as the reader gives it (``can1``, ``1``, ``vcan1``)
    or its trailing number (so ``1`` matches ``can1``)."""
    key = str(channel)
    hit = table.get(key)
    if hit is None and key and key[-1].isdigit():
        digits = key[len(key.rstrip("0123456789")) :]
        hit = table.get(str(int(digits)))
    return hit


# -- many logs -------------------------------------------------------------------


def log_files(paths: Iterable[str | Path]) -> list[Path]:
    """Every log among ``paths``; a folder contributes its log files (sorted, not recursive)."""
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            out.extend(
                sorted(f for f in p.iterdir() if f.is_file() and log_suffix(f) in MESSAGE_READERS)
            )
        else:
            out.append(p)
    return out


def output_paths(logs: Sequence[Path], out: Path | None, csv_dir: Path | None,
                 out_suffix: str | None) -> list[tuple[Path | None, Path | None]]:
    """Where each log's outputs go: for one log ``out``/``csv_dir`` as given, for several one per log in them."""
    if len(logs) == 1:
        return [(out, csv_dir)]
    stems = _unique_stems(logs)
    pairs: list[tuple[Path | None, Path | None]] = []
    for log, stem in zip(logs, stems):
        suffix = out_suffix or "".join(log.suffixes[-2:] if log.suffix.lower() == ".gz" else log.suffixes[-1:])
        pairs.append((out / f"{stem}-replay{suffix}" if out is not None else None,
                      csv_dir / stem if csv_dir is not None else None))
    return pairs


def _unique_stems(logs: Sequence[Path]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for log in logs:
        stem = log.name.split(".")[0] or "log"
        n = seen.get(stem, 0)
        seen[stem] = n + 1
        out.append(stem if n == 0 else f"{stem}-{n}")
    return out


def _replay_job(job: tuple[Any, ...]) -> ReplayResult | LogError:
    path, config_source, config_raw, kwargs = job
    config = config_from_data(config_raw, source=config_source)
    try:
        result = replay_log(path, config, **kwargs)
    except LogError as err:
        return err
    result.data = None if not kwargs.get("keep") else result.data
    return result


def replay_many(
    logs: Sequence[Path],
    config: Config,
    outputs: Sequence[tuple[Path | None, Path | None]],
    jobs: int | None = None,
    **kwargs: Any,
) -> list[ReplayResult | LogError]:
    """Replay ``logs`` in parallel processes (``jobs``, default every core); results in input order.

    A log that cannot be read gives its :class:`LogError` in its place; the others go on.
    """
    work = [
        (str(log), config.source, dict(config.raw), {**kwargs, "out": out, "csv_dir": csv})
        for log, (out, csv) in zip(logs, outputs)
    ]
    n = min(len(work), jobs or os.cpu_count() or 1)
    if n <= 1:
        return [_replay_job(w) for w in work]
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(n) as pool:
        return pool.map(_replay_job, work, chunksize=1)


# -- real time -----------------------------------------------------------------------


@dataclass
class PlayStats:
    """What a real-time play did."""

    #: frames sent
    sent: int = 0
    #: sends that failed (counted, not retried)
    failed: int = 0
    #: gaps longer than ``max_gap_s`` that were shortened
    gaps_shortened: int = 0
    #: frames sent later than ``late_after_s`` after their deadline
    late: int = 0
    #: passes over the logs
    passes: int = 0


class RealtimePlayer:
    """Plays log frames onto buses at their original pace (``canplayer`` / the CANoe replay block).

    * ``start``: ``"now"`` sends the first frame at once; ``"offset"`` first
      waits the first frame's offset from the start of the measurement (its
      timestamp when the log's timestamps are relative, nothing when absolute);
    * ``loops``: passes over the logs (0 = until stopped);
    * ``channel_map``: log channel (as text) -> name of a bus in ``buses``;
      frames of other channels go to the ``"default"`` bus;
    * ``max_gap_s``: a gap between two frames longer than this is shortened to
      it, so a pause in the recording does not stall the player;
    * deadlines are absolute (``start + frame offset``) on ``clock``; a late
      frame is sent at once and counted, never shifting the ones after it.
    """

    def __init__(
        self,
        logs: Sequence[Path],
        buses: Mapping[str, can.BusABC],
        clock: Any,
        *,
        start: str = "now",
        loops: int = 1,
        channel_map: Mapping[str, str] | None = None,
        max_gap_s: float = 1.0,
        skip_bad: bool = False,
        late_after_s: float = 0.005,
    ) -> None:
        if start not in ("now", "offset"):
            raise LogError(f"--start: expected 'now' or 'offset', but got {start!r}")
        if "default" not in buses:
            raise LogError("expected a 'default' bus to play onto")
        self.logs = list(logs)
        self.buses = dict(buses)
        self.clock = clock
        self.start = start
        self.loops = loops
        self.channel_map = dict(channel_map or {})
        self.max_gap_s = max_gap_s
        self.skip_bad = skip_bad
        self.late_after_s = late_after_s
        self.stats = PlayStats()
        self._stop = False
        for ch, name in self.channel_map.items():
            if name not in self.buses:
                raise LogError(
                    f"--map-channel {ch}={name}: expected a bus name of {sorted(self.buses)}, but got {name!r}"
                )

    def stop(self) -> None:
        """Ask :meth:`run` to return after the frame it is waiting for (safe from a signal handler)."""
        self._stop = True

    def run(self) -> PlayStats:
        """Play until the loops are done or :meth:`stop` is called."""
        clock = self.clock
        base = clock.now()
        play_t = 0.0  # play time of the previous frame, s (gaps shortened)
        first_pass = True
        n = 0
        while not self._stop and (self.loops == 0 or n < self.loops):
            n += 1
            self.stats.passes = n
            for log in self.logs:
                prev_ts: float | None = None
                for msg in LogSource(log, skip_bad=self.skip_bad):
                    if self._stop:
                        return self.stats
                    if prev_ts is None:
                        lead = 0.0
                        if first_pass and self.start == "offset" and msg.timestamp < 1e9:
                            lead = max(0.0, msg.timestamp)
                        elif not first_pass:
                            lead = 0.0
                        play_t += lead
                        first_pass = False
                    else:
                        gap = msg.timestamp - prev_ts
                        if gap > self.max_gap_s:
                            gap = self.max_gap_s
                            self.stats.gaps_shortened += 1
                        play_t += max(0.0, gap)
                    prev_ts = msg.timestamp
                    deadline = base + play_t
                    now = clock.now()
                    if now < deadline:
                        clock.sleep_until(deadline)
                    elif now - deadline > self.late_after_s:
                        self.stats.late += 1
                    self._send(msg)
        return self.stats

    def _send(self, msg: can.Message) -> None:
        name = lookup_channel(self.channel_map, msg.channel) or "default" if self.channel_map else "default"
        bus = self.buses[name]
        out = can.Message(
            arbitration_id=msg.arbitration_id, is_extended_id=msg.is_extended_id, is_remote_frame=msg.is_remote_frame,
            is_error_frame=msg.is_error_frame, is_fd=msg.is_fd, bitrate_switch=msg.bitrate_switch, dlc=msg.dlc,
            data=msg.data, check=False,
        )
        try:
            bus.send(out, timeout=0.01)
            self.stats.sent += 1
        except (can.CanError, OSError, ValueError) as err:
            self.stats.failed += 1
            if self.stats.failed == 1 or self.stats.failed % 1000 == 0:
                LOG.warning("send failed (%d so far): %s", self.stats.failed, err)

