"""The HiL daemon: the frame loop composed of its parts.

Per frame (the measured *compute*, see :mod:`auxhil.runtime.loop`):

1. drain every bus (bounded), each frame handed to ``codec.feed`` and queued for the recorder
   (written by its own thread, :mod:`auxhil.bus.recorder`),
2. ``codec.inputs(now)`` (newest value per input, timeouts applied),
3. ``plant.step(inputs)`` once (plus bounded catch-up steps after skipped frames),
4. ``codec.frames_due(tick, frame_s, outputs, status)`` on the cycle-time grid,
   each frame sent on its role's bus and recorded.

The parts, each built once at start and then only run:

* :class:`~auxhil.runtime.busio.BusSet`: the simulator's buses;
* :class:`~auxhil.runtime.ecudriver.EcuDriver`: the built-in ECU emulator on
  its own buses, sending right after each wake-up, before the compute;
* :class:`~auxhil.runtime.reloader.Reloader`: SIGHUP reloads, built off the
  frame and handed over at a frame boundary;
* :class:`~auxhil.runtime.watchdog.Watchdog`: ``READY=1``, ``WATCHDOG=1``
  and ``STOPPING=1`` towards systemd;
* :class:`~auxhil.runtime.status.StatusReport` and
  :class:`~auxhil.runtime.status.StatusLine`: the ``SIM_Status`` fields and
  the live status line;
* :class:`~auxhil.runtime.realtime.GcPolicy`: no automatic garbage
  collection inside a frame.

Between frames (housekeeping, in the frame's slack) the ECU driver reads
what the simulator sent, lost buses are reopened, a finished reload is
swapped in, the ``SIM_Status`` fields are refreshed, the watchdog beats
(and the young GC generations are collected), the status line is written,
and then every observer in :attr:`Daemon.observers` is called with
``(tick, now)``: benchmarks and tools watch the daemon there.

Signals: SIGTERM and SIGINT stop the loop after the current frame (then
flush, close, summary, exit 0).  SIGHUP reloads the parameter file.  While
recording, SIGXFSZ is ignored: a file size limit ends the recording (its
write fails with EFBIG), not the daemon.
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

from auxhil.bus.codec import Codec, SimStatus
from auxhil.bus.recorder import KICK_EVERY, Recorder
from auxhil.bus.txfaults import TxFaults
from auxhil.config import Config
from auxhil.ecu import EcuEmulator
from auxhil.faults import FaultSession
from auxhil.plant.plant import build_plant
from auxhil.runtime.busio import BusSet, Opener, check_fd
from auxhil.runtime.busparams import BusParams
from auxhil.runtime.clock import Clock, MonotonicClock
from auxhil.runtime.control import ControlOptions, ControlPart, status_dict
from auxhil.runtime.ecudriver import EcuDriver, EcuSource
from auxhil.runtime.loop import FrameLoop, StatsSnapshot
from auxhil.runtime.notify import Notifier
from auxhil.runtime.plantfaults import PlantFaultCatalogue
from auxhil.runtime.realtime import GcPolicy, apply_realtime, rss_bytes
from auxhil.runtime.reloader import RESTART_SECTIONS, Reloader
from auxhil.runtime.status import StatusLine, StatusReport, status_line
from auxhil.runtime.watchdog import Watchdog

__all__ = ["RESTART_SECTIONS", "Daemon", "DaemonResult", "Observer", "apply_realtime", "rss_bytes"]

LOG = logging.getLogger(__name__)

#: share of the frame one bus's drain may feed frames for, as much again to shed a flood (dropped, counted)
DRAIN_SHARE = 0.25

#: called after the daemon's housekeeping of every frame with ``(tick, now)``, outside the compute
Observer = Callable[[int, float], None]


@dataclass
class DaemonResult:
    """What a daemon run did (also logged as the summary)."""

    stop_reason: str | None
    stats: StatsSnapshot
    #: simulated time reached, s
    sim_time_s: float
    #: port name -> counters
    bus: dict[str, dict[str, int]]
    #: the codec's counters
    codec: dict[str, Any]
    #: device name -> faults
    device_faults: dict[str, int]
    #: parameter reloads applied / refused
    reloads: int
    reloads_refused: int
    #: frames recorded (received + sent) that reached the file, 0 without a recorder
    recorded: int = 0
    extra: dict[str, Any] = field(default_factory=dict)
    #: the recorder's counters (enqueued, written, dropped, write_errors, unwritten); empty without one
    recording: dict[str, int] = field(default_factory=dict)

    def summary(self) -> str:
        bus = ", ".join(
            f"{name} rx {c['received']} tx {c['sent']} dropped {c['dropped']} lost {c['losses']}"
            for name, c in self.bus.items()
        )
        faults = ", ".join(f"{k} {v}" for k, v in self.device_faults.items() if v) or "none"
        return (
            f"auxhil stopped ({self.stop_reason}) at t={self.sim_time_s:.2f} s: {self.stats.line()}; "
            f"bus {bus}; device faults {faults}; reloads {self.reloads} (refused {self.reloads_refused})"
            + (
                f"; recorded {self.recorded} frames (queued {self.recording['enqueued']}, dropped "
                f"{self.recording['dropped']}, write errors {self.recording['write_errors']})"
                if self.recording
                else ""
            )
            + (
                f"; simulated time caught up {self.extra['catchup_steps']} steps, jumped {self.extra['resyncs']} times"
                if self.extra.get("catchup_steps") or self.extra.get("resyncs")
                else ""
            )
        )


def _counters_dict(obj: object) -> dict[str, Any]:
    if obj is None:
        return {}
    if isinstance(obj, dict):
        return dict(obj)
    if hasattr(obj, "__dataclass_fields__"):
        return {k: getattr(obj, k) for k in obj.__dataclass_fields__}
    return {"value": obj}


class Daemon:
    """The simulator daemon; build it, then :meth:`run` it (or :meth:`step_frames` in tests).

    ``config``: the checked parameters; ``config_path``/``overrides``: where
    a SIGHUP reload reads them again.  ``ecu``: a scenario for the built-in
    ECU emulator, or an emulator-like object (``frames_due``, ``duration_s``;
    ``None``: no emulator); ``ecu_loop``: play it again from the start when
    it ends.  ``record``: a log path for every received and sent frame.
    ``status_stream`` gets the live status line, ``summary_stream`` (default:
    the status stream) the summary at the stop.  ``clock``/``opener``/
    ``notifier`` are the seams for tests; ``observers`` are called between
    frames (see the module notes, and :meth:`add_observer`).
    """

    def __init__(
        self,
        config: Config,
        *,
        config_path: Path | None = None,
        overrides: Mapping[str, Any] | None = None,
        ecu: Any = None,
        ecu_loop: bool = True,
        record: Path | None = None,
        record_max_bytes: int | None = None,
        duration_s: float | None = None,
        clock: Clock | None = None,
        opener: Opener | None = None,
        notifier: Notifier | None = None,
        status_stream: TextIO | None = None,
        summary_stream: TextIO | None = None,
        observers: list[Observer] | None = None,
        control: ControlOptions | None = None,
    ) -> None:
        self.config = config
        rt = config.runtime
        self.frame_s = rt.frame_s
        self.clock: Clock = clock if clock is not None else MonotonicClock(spin_s=rt.spin_s)
        self.notifier = notifier if notifier is not None else Notifier()
        self.status_stream = status_stream
        self.summary_stream = summary_stream if summary_stream is not None else status_stream
        self.plant = build_plant(config, "hil")
        self.codec = Codec.from_config(config, self.plant.output_names)
        bus_params = config.section("bus", BusParams)
        check_fd(bus_params, self.codec, config.source)
        self.buses = BusSet(bus_params, tuple(self.codec.roles), self.codec.receive_filters, opener)
        for port in self.buses.ports:  # a flood may take this much of the frame, the same again to shed it
            port.bound_drain(DRAIN_SHARE * self.frame_s, self.clock.now)
        self.ecu_driver = self._ecu_driver(ecu, ecu_loop, bus_params, opener)
        self.record_path = record
        self.record_max_bytes = record_max_bytes
        self.recorder: Recorder | None = None
        self.duration_s = duration_s
        self._end_tick = None if duration_s is None else max(1, round(duration_s / self.frame_s))
        self.reloader = Reloader(config_path, overrides or {}, self.frame_s, self.plant.output_names,
                                 timer=self.clock.now)
        self.watchdog = Watchdog(
            self.notifier, self.frame_s, rt.status_interval_s, rt.watchdog_max_overruns, rt.watchdog_strict
        )
        #: what SIM_Status reports; refreshed every 0.1 s (worst compute time: of that 0.1 s)
        self.status = SimStatus()
        self.status_report = StatusReport(self.status, self.frame_s)
        self.status_writer = StatusLine(status_stream, rt.status_interval_s, self.frame_s)
        self.gc = GcPolicy(rt.gc_freeze)
        #: called after the housekeeping of every frame with ``(tick, now)``
        self.observers: list[Observer] = list(observers or [])
        self.loop = FrameLoop(
            self.clock,
            self.frame_s,
            self._frame,
            policy=rt.overrun_policy,
            housekeeping=self._housekeeping,
            prepare=self.ecu_driver.prepare if self.ecu_driver is not None else None,
            warm=self._warm if self.clock.wall_clock else None,  # simulated time: nothing to warm
            warmup_s=rt.warmup_s,
            stats_interval_s=rt.stats_interval_s,
            name="auxhil",
        )
        self.outputs: dict[str, float] = {}
        #: extra plant steps taken to catch up after skipped frames, and jumps of simulated time
        self.catchup_steps = 0
        self.resyncs = 0
        self._catchup_max = rt.catchup_max_steps
        self._resync_frames = max(1, round(rt.resync_after_s / self.frame_s))
        self._ready_sent = False
        self._wall = time.time
        self._started = False
        self._closed = False
        #: the control plane (``control``): the hub the frame exchanges with, the server beside it
        self.faults: PlantFaultCatalogue | None = None
        self._tx_faults = TxFaults(self.codec.scheduler)
        if control is not None:
            sent = tuple(tx.message for tx in self.codec.sent_messages)
            signals = tuple(sorted({s.name for m in sent for s in m.signals}))
            self.faults = PlantFaultCatalogue(self._fault_session(), tuple(m.name for m in sent), signals)
        self.control = (
            ControlPart(control, config, self.plant.output_names, record, self.faults) if control is not None else None
        )
        self.hub = self.control.hub if self.control is not None else None
        self._hub_status: dict[str, Any] | None = None
        #: the frame for the control hub (tick, time, inputs, outputs), handed over in the frame's slack
        self._hub_frame: tuple[int, float, Mapping[str, float], Mapping[str, float]] | None = None
        # hot-path bindings
        self._feed = self.codec.feed
        self._record: Callable[[Any], object] | None = None
        self._single_port = self.buses.ports[0] if len(self.buses.ports) == 1 else None

    def _fault_session(self) -> FaultSession:
        """The faults of the current plant and of the simulator's sends."""
        return FaultSession(self.plant, bus=self._tx_faults)

    def _ecu_driver(self, ecu: Any, loop: bool, bus_params: BusParams, opener: Opener | None) -> EcuDriver | None:
        if ecu is None:
            return None
        source: EcuSource = (
            ecu  # an emulator-like object (auxhil.testing's handle)
            if hasattr(ecu, "frames_due")
            else EcuEmulator(ecu, Codec.from_config(self.config, self.plant.output_names))
        )
        buses = BusSet(bus_params, tuple(self.codec.roles), lambda _role: [], opener, owner="ECU emulator")
        return EcuDriver(source, buses, self.frame_s, self.clock.now, loop=loop)

    # -- compatible views of the parts -------------------------------------

    @property
    def ecu(self) -> Any:
        """The built-in ECU emulator (None without one)."""
        return self.ecu_driver.ecu if self.ecu_driver is not None else None

    @property
    def ecu_buses(self) -> BusSet | None:
        return self.ecu_driver.buses if self.ecu_driver is not None else None

    @property
    def ecu_loop(self) -> bool:
        return self.ecu_driver.loop if self.ecu_driver is not None else True

    @property
    def config_path(self) -> Path | None:
        return self.reloader.path

    @property
    def overrides(self) -> dict[str, Any]:
        return self.reloader.overrides

    @property
    def healthy(self) -> bool:
        """The watchdog's verdict at its latest beat."""
        return self.watchdog.healthy

    @property
    def reloads(self) -> int:
        return self.reloader.applied

    @property
    def reloads_refused(self) -> int:
        return self.reloader.refused

    def add_observer(self, observer: Observer) -> None:
        """Call ``observer(tick, now)`` after the housekeeping of every frame (outside the compute)."""
        self.observers.append(observer)

    def control_status(self) -> dict[str, Any]:
        """The loop's status as the control server reports it (built between frames)."""
        return status_dict(
            self.loop.stats.snapshot().as_dict(),
            {p.name: p.counters() for p in self.buses.ports},
            self.codec,
            self.watchdog.healthy,
            self.buses.up,
        )

    def status_line(self) -> str:
        return status_line(self.plant, self.outputs, self.loop.stats, self.buses, self.watchdog.healthy)

    # -- the frame -----------------------------------------------------------

    def _frame(self, tick: int) -> None:
        now = self.clock.now()
        record = self._record
        feed = self._feed
        for port, role in self.buses.readers:
            port.drain(feed, now, role, record)
        codec = self.codec
        plant = self.plant
        behind = tick - plant.tick  # frames the plant's time is behind the wall-clock grid (skips)
        if behind > self._resync_frames:  # a long stall: simulated time jumps, the states stay
            plant.tick = tick
            self.resyncs += 1
            behind = 0
        u: Mapping[str, float] = codec.inputs(now)
        hub = self.hub
        if hub is not None:  # overrides, stimuli and faults applied at this frame boundary
            u = hub.begin_frame(tick, plant.time_s, u)
        outputs = plant.step(u)
        if behind > 0:  # catch up after skipped frames, a bounded number of steps per frame
            for _ in range(min(behind, self._catchup_max - 1)):
                outputs = plant.step(u)
                self.catchup_steps += 1
        self.outputs = outputs
        if hub is not None:  # published after the frame's bus frames are sent (housekeeping)
            self._hub_frame = (tick, outputs["time_s"], u, outputs)
        due = codec.frames_due(tick, self.frame_s, outputs, self.status, self._wall())
        if due:
            single = self._single_port
            by_role = self.buses.by_role
            for role, msg in due:
                msg.is_rx = False
                port = single if single is not None else by_role[role]
                sent = port.send(msg, now)
                if sent and record is not None:  # a dropped frame never was on the bus
                    msg.channel = port.channel  # recorded on the bus it went through, like the received ones
                    record(msg)

    def _housekeeping(self, tick: int, now: float) -> None:
        hub_frame = self._hub_frame
        if hub_frame is not None and self.hub is not None:
            # the board, the captures and the answers: after the bus frames went out, at the frame boundary
            self._hub_frame = None
            self.hub.end_frame(*hub_frame, self._hub_status)
            self._hub_status = None
        if self.ecu_driver is not None:
            self.ecu_driver.service(now)
        if not self.buses.up:
            self.buses.poll(now)
        reloaded = self.reloader.poll(self.config, self.plant)
        if reloaded is not None:
            self.plant = reloaded.plant
            self.config = reloaded.config  # runtime settings are read once at start (a restart applies them)
        swapped = self.control.swap.take(self.plant, tick + 1) if self.control is not None else None
        if swapped is not None:
            self.config, self.plant = swapped
        if (reloaded is not None or swapped is not None) and self.faults is not None:
            self.faults.rebind(self._fault_session)  # the active faults on the new plant too
        frames = tick + 1  # on the wall-clock grid: skipped frames count, so these never drift or stall
        if self.status_report.due(frames):
            self.status_report.refresh(self.loop.stats, self.plant, self.buses)
            if self.hub is not None:
                self._hub_status = self.control_status()
        if self.watchdog.due(frames):
            self.watchdog.beat(self.loop.stats.overruns, self.loop.stats.frames)
            self.gc.collect_young()
        if self.status_writer.due(frames) and self.status_writer.stream is not None:
            self.status_writer.write(self.status_line())
        if not self._ready_sent:
            self._ready_sent = True
            self.watchdog.ready(f"serving {self.buses.params.interface} {self.buses.params.channel}")
        if self._end_tick is not None and frames >= self._end_tick:
            self.loop.request_stop()
        for observer in self.observers:
            observer(tick, now)
        if self.recorder is not None and not tick & (KICK_EVERY - 1):
            self.recorder.kick()  # the loop sleeps next: the recorder's writer writes in the slack

    def _warm(self, tick: int) -> None:
        """``runtime.warmup_s`` before the deadline of ``tick``: the frame's code run ahead.

        The frames that arrived so far are received (fed and recorded as the
        frame itself would: the frame then reads what arrives until its
        deadline, and the newest value of each input wins as always); the
        plant step and an output message are rehearsed without keeping
        anything.  Nothing the frame computes changes; its code and data are
        in the CPU caches when it starts.
        """
        now = self.clock.now()
        record = self._record
        feed = self._feed
        for port, role in self.buses.readers:
            port.drain(feed, now, role, record)
        self.plant.rehearse()
        self.codec.rehearse()

    # -- reload ------------------------------------------------------------

    def request_reload(self) -> None:
        """Reload the parameter file at the next frame boundary (async-signal safe)."""
        self.reloader.request()

    # -- life cycle --------------------------------------------------------

    def start(self) -> None:
        """Open buses and the recorder; apply the real-time options."""
        if self._started:
            return
        self._started = True
        self.buses.open()
        opened = False
        try:
            if self.ecu_driver is not None:
                self.ecu_driver.open()
            if self.record_path is not None:
                # the writer thread at the loop's priority (see auxhil.bus.recorder)
                self.recorder = Recorder(
                    self.record_path,
                    max_bytes=self.record_max_bytes,
                    priority=self.config.runtime.realtime_priority,
                )
                self._record = self.recorder.record
            if self.control is not None:
                self.control.start(self._announce)
            opened = True
        finally:
            if not opened:  # whatever stopped the start (also Ctrl-C): close what was opened
                self.close()
        apply_realtime(self.config.runtime)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.reloader.close()  # stopped in the middle of a reload
        if self.control is not None:
            self.control.stop()
        self.gc.restore()
        if self.ecu_driver is not None:
            self.ecu_driver.close()
        self.buses.close()
        self._record = None
        if self.recorder is not None:
            try:
                self.recorder.close()
            finally:
                self.recorder = None

    def _announce(self, line: str) -> None:
        stream = self.summary_stream
        if stream is not None:
            stream.write(line + "\n")
            stream.flush()

    def step_frames(self, n: int) -> None:
        """Run ``n`` more frames on the daemon's clock (tests: a FakeClock); no signals, no summary."""
        self.start()
        self.loop.run_frames(max_frames=n)

    def run(self, install_signals: bool = True) -> DaemonResult:
        """Run until stopped (signal, duration, overrun policy); close everything; return the result."""
        old: dict[int, Any] = {}
        try:
            self.start()
            if install_signals and threading.current_thread() is threading.main_thread():
                old = self._install_signals()
            self.gc.freeze()
            self.loop.run()
        finally:
            self.watchdog.stopping()
            for sig, handler in old.items():
                signal.signal(sig, handler)
            recorder = self.recorder
            self.close()
        result = self.result(recorder.counters().as_dict() if recorder is not None else None)
        LOG.info("%s", result.summary())
        if self.summary_stream is not None:
            try:
                self.summary_stream.write(result.summary() + "\n")
                self.summary_stream.flush()
            except (OSError, ValueError):  # a closed pipe: the summary is in the log
                pass
        return result

    def result(self, recording: dict[str, int] | None = None) -> DaemonResult:
        recording = dict(recording or {})
        return DaemonResult(
            stop_reason=self.loop.stop_reason,
            stats=self.loop.stats.snapshot(),
            sim_time_s=self.plant.time_s,
            bus={p.name: p.counters() for p in self.buses.ports},
            codec=_counters_dict(getattr(self.codec, "counters", None)),
            device_faults=dict(self.plant.counters.device_faults),
            reloads=self.reloads,
            reloads_refused=self.reloads_refused,
            recorded=recording.get("written", 0),
            recording=recording,
            extra={"catchup_steps": self.catchup_steps, "resyncs": self.resyncs, "watchdog": self.watchdog.counters()},
        )

    def _install_signals(self) -> dict[int, Any]:
        def stop(signum: int, _frame: FrameType | None) -> None:
            self.loop.request_stop()

        def hup(signum: int, _frame: FrameType | None) -> None:
            self.request_reload()

        old: dict[int, Any] = {}
        for sig, handler in ((signal.SIGTERM, stop), (signal.SIGINT, stop), (signal.SIGHUP, hup)):
            old[sig] = signal.signal(sig, handler)
        if self.recorder is not None:  # a file size limit ends the recording (EFBIG), not the daemon
            old[signal.SIGXFSZ] = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        return old
