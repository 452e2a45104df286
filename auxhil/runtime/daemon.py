"""The HiL daemon: plant + codec + buses (+ built-in ECU emulator, + recorder) on the frame loop.

Per frame (the measured *compute*, see :mod:`auxhil.runtime.loop`):

1. drain every bus (bounded), each frame handed to ``codec.feed`` and the recorder,
2. ``codec.inputs(now)`` (newest value per input, timeouts applied),
3. ``plant.step(inputs)`` once,
4. ``codec.frames_due(tick, frame_s, outputs, status)`` on the cycle-time grid,
   each frame sent on its role's bus and recorded.

Right after each wake-up, before the measured compute, the built-in ECU
emulator sends its command frames due at that tick (so they are fresh even
after a stall, as from a real ECU that kept sending).  Between frames
(housekeeping, in the frame's slack): the emulator reads what the simulator
sent, lost buses are reopened, the recorder is flushed (at least
once a second), a prepared parameter reload is swapped in, and once per
status interval the ``SIM_Status`` fields are refreshed, the one-line status
is written, systemd's watchdog is fed while the loop is healthy and the young
garbage-collector generations are collected.

Signals: SIGTERM and SIGINT stop the loop after the current frame (then
flush, close, summary, exit 0).  SIGHUP reloads the parameter file: it is
read and checked in a helper thread (frames keep running; the interpreter's
switch interval is lowered meanwhile so the loop gets the GIL back quickly)
and the new plant parameters take effect at a frame boundary, the device
states carried over.  An invalid file is refused, the error logged, the old
parameters kept.  Changes outside the plant's sections (``runtime``,
``bus``, ``mapping``) are logged as needing a restart and not applied.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import logging
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

import can
import numpy as np

from auxhil.config import Config, load_config
from auxhil.errors import AuxhilError, ConfigError
from auxhil.plant.plant import Plant, build_plant
from auxhil.runtime.busio import BusSet, Opener
from auxhil.runtime.busparams import BusParams
from auxhil.runtime.clock import Clock, MonotonicClock
from auxhil.runtime.loop import FrameLoop, StatsSnapshot
from auxhil.runtime.notify import Notifier

LOG = logging.getLogger(__name__)

#: sections whose changes a SIGHUP reload does not apply (they need a restart)
RESTART_SECTIONS = ("runtime", "bus", "mapping")

_MCL_CURRENT = 1
_MCL_FUTURE = 2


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
    #: frames recorded (received + sent), 0 without a recorder
    recorded: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> str:
        bus = ", ".join(
            f"{name} rx {c['received']} tx {c['sent']} dropped {c['dropped']} lost {c['losses']}"
            for name, c in self.bus.items()
        )
        faults = ", ".join(f"{k} {v}" for k, v in self.device_faults.items() if v) or "none"
        return (
            f"auxhil stopped ({self.stop_reason}) at t={self.sim_time_s:.2f} s: {self.stats.line()}; "
            f"bus {bus}; device faults {faults}; reloads {self.reloads} (refused {self.reloads_refused})"
            + (f"; recorded {self.recorded} frames" if self.recorded else "")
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


def _transfer_state(old: Plant, new: Plant) -> None:
    """Carry the simulation state of ``old`` over to ``new`` (same devices, new parameters)."""
    new.tick = old.tick
    new.belt_state = old.belt_state
    new._belt_started = old._belt_started
    new.counters = old.counters
    for i, dev in enumerate(new.devices):
        if i >= len(old.devices) or old.devices[i].name != dev.name:
            continue
        x_old = old.states[i]
        x_new = new.states[i]
        same = type(x_old) is type(x_new)
        if same and isinstance(x_old, np.ndarray):
            same = x_old.shape == x_new.shape
        if same:
            new.states[i] = x_old
            new.held[i] = dict(old.held[i])
        else:
            LOG.warning("reload: %s state layout changed, the device starts from its initial state", dev.name)


def rss_bytes() -> int:
    """Resident set size of this process, bytes (0 where /proc is missing)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def apply_realtime(runtime: Any) -> list[str]:
    """SCHED_FIFO, CPU affinity and mlockall as configured; returns what could not be applied."""
    problems: list[str] = []
    if runtime.cpu_affinity:
        try:
            os.sched_setaffinity(0, set(runtime.cpu_affinity))
        except (OSError, AttributeError) as err:
            problems.append(f"runtime.cpu_affinity: could not pin to {list(runtime.cpu_affinity)}: {err}")
    if runtime.realtime_priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(runtime.realtime_priority))
        except (OSError, AttributeError) as err:
            problems.append(
                f"runtime.realtime_priority: could not set SCHED_FIFO {runtime.realtime_priority} "
                f"(needs CAP_SYS_NICE or LimitRTPRIO): {err}"
            )
    if runtime.lock_memory:
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
                errno = ctypes.get_errno()
                problems.append(
                    f"runtime.lock_memory: mlockall failed ({os.strerror(errno)}; needs CAP_IPC_LOCK "
                    "or LimitMEMLOCK=infinity)"
                )
        except (OSError, AttributeError) as err:
            problems.append(f"runtime.lock_memory: mlockall unavailable: {err}")
    for p in problems:
        LOG.warning("%s", p)
    return problems


class Daemon:
    """The simulator daemon; build it, then :meth:`run` it (or :meth:`step_frames` in tests).

    ``config``: the checked parameters; ``config_path``/``overrides``: where
    a SIGHUP reload reads them again.  ``ecu``: a scenario for the built-in
    ECU emulator (``None``: no emulator); ``ecu_loop``: play it again from
    the start when it ends.  ``record``: a log path for every received and
    sent frame.  ``status_stream`` gets the live status line,
    ``summary_stream`` (default: the status stream) the summary at the stop.
    ``clock``/``opener``/``notifier`` are the seams for tests.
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
    ) -> None:
        from auxhil.bus.codec import Codec

        self.config = config
        self.config_path = config_path
        self.overrides: dict[str, Any] = dict(overrides or {})
        rt = config.runtime
        self.frame_s = rt.frame_s
        self.clock: Clock = clock if clock is not None else MonotonicClock(spin_s=rt.spin_s)
        self.notifier = notifier if notifier is not None else Notifier()
        self.status_stream = status_stream
        self.summary_stream = summary_stream if summary_stream is not None else status_stream
        self.plant = build_plant(config, "hil")
        self.codec = Codec.from_config(config, self.plant.output_names)
        bus_params = config.section("bus", BusParams)
        self.buses = BusSet(bus_params, tuple(self.codec.roles), self.codec.receive_filters, opener)
        self.ecu: Any = None
        self.ecu_buses: BusSet | None = None
        self._ecu_ticks = 0
        self._ecu_last = 0
        self._ecu_feed: Any = _discard
        self.ecu_loop = ecu_loop
        if ecu is not None:
            if hasattr(ecu, "frames_due"):
                self.ecu = ecu  # an emulator-like object (auxhil.testing's handle)
            else:
                from auxhil.ecu import EcuEmulator

                self.ecu = EcuEmulator(ecu, Codec.from_config(config, self.plant.output_names))
            duration = float(self.ecu.duration_s)
            self._ecu_ticks = max(1, round(duration / self.frame_s)) if math.isfinite(duration) else 0
            self._ecu_feed = getattr(self.ecu, "feed", None) or _discard
            self.ecu_buses = BusSet(bus_params, tuple(self.codec.roles), lambda _role: [], opener)
        self.record_path = record
        self.record_max_bytes = record_max_bytes
        self.recorder: Any = None
        self.duration_s = duration_s
        self._end_tick = None if duration_s is None else max(1, round(duration_s / self.frame_s))
        self.loop = FrameLoop(
            self.clock,
            self.frame_s,
            self._frame,
            policy=rt.overrun_policy,
            housekeeping=self._housekeeping,
            prepare=self._ecu_send if self.ecu is not None else None,
            warm=self._warm if self.clock.wall_clock else None,  # simulated time: nothing to warm
            warmup_s=rt.warmup_s,
            stats_interval_s=rt.stats_interval_s,
            name="auxhil",
        )
        beat_s = rt.status_interval_s if rt.status_interval_s > 0 else 1.0
        if self.notifier.watchdog_s is not None:
            beat_s = min(beat_s, self.notifier.watchdog_s / 2.0)
        self._beat_every = max(1, round(beat_s / self.frame_s))
        self._status_every = max(1, round(rt.status_interval_s / self.frame_s)) if rt.status_interval_s > 0 else 0
        self._last_beat_overruns = 0
        self._next_beat = self._beat_every
        self._next_status = self._status_every
        #: SIM_Status fields are refreshed every this many frames (0.1 s, the DBC's SIM_Status cycle)
        self._status_refresh_every = max(1, round(0.1 / self.frame_s))
        self._next_refresh = self._status_refresh_every
        self.healthy = True
        self.outputs: dict[str, float] = {}
        self._faults_seen: dict[str, int] = {}
        from auxhil.bus.codec import SimStatus

        #: what SIM_Status reports; refreshed every 0.1 s (worst compute time: of that 0.1 s)
        self.status = SimStatus()
        self._ready_sent = False
        self._reload_requested = False
        self._reload_thread: threading.Thread | None = None
        self._reload_result: tuple[Config, Plant] | BaseException | None = None
        self._reload_lock = threading.Lock()
        self.reloads = 0
        #: extra plant steps taken to catch up after skipped frames, and jumps of simulated time
        self.catchup_steps = 0
        self.resyncs = 0
        self._catchup_max = rt.catchup_max_steps
        self._resync_frames = max(1, round(rt.resync_after_s / self.frame_s))
        self.reloads_refused = 0
        self._wall = time.time
        self._gc_managed = False
        self._started = False
        self._closed = False
        # hot-path bindings
        self._feed = self.codec.feed
        self._record: Any = None
        self._single_port = self.buses.ports[0] if len(self.buses.ports) == 1 else None

    # -- status ------------------------------------------------------------

    def _update_status(self) -> None:
        """Refresh the ``SIM_Status`` fields from the loop statistics, plant counters and buses."""
        st = self.status
        stats = self.loop.stats
        counters = self.plant.counters
        faults = counters.device_faults
        flags = 0
        for i, dev in enumerate(self.plant.devices):
            name = dev.name
            if name in counters.faulted_now or faults.get(name, 0) > self._faults_seen.get(name, 0):
                flags |= 1 << i
        self._faults_seen = dict(faults)
        st.overruns = stats.overruns
        st.worst_compute_us = stats.take_interval_max() * 1e6
        st.fault_flags = flags
        st.bus_errors = self.buses.errors

    def status_line(self) -> str:
        o = self.outputs
        snap = self.loop.stats
        med, p99, mx = snap.recent_us()
        port = self.buses.ports[0]

        def g(name: str) -> float:
            v = o.get(name, math.nan)
            return float(v)

        return (
            f"t={self.plant.time_s:8.2f}s eng {g('engine_speed_rpm'):5.0f}rpm "
            f"T ac {g('ac_torque_nm'):5.1f} alt {g('alt_torque_nm'):5.1f} pump {g('pump_torque_nm'):5.1f} "
            f"crank {g('crank_load_torque_nm'):5.1f}Nm | alt {g('alt_current_a'):6.1f}A "
            f"{g('battery_voltage_v'):5.2f}V | frame {med:4.0f}/{p99:4.0f}/{mx:4.0f}us "
            f"ovr {snap.overruns} skip {snap.skipped} | rx {port.received} tx {port.sent} "
            f"{'up' if self.buses.up else 'DOWN'}"
        )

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
        u = codec.inputs(now)
        outputs = plant.step(u)
        if behind > 0:  # catch up after skipped frames, a bounded number of steps per frame
            for _ in range(min(behind, self._catchup_max - 1)):
                outputs = plant.step(u)
                self.catchup_steps += 1
        self.outputs = outputs
        due = codec.frames_due(tick, self.frame_s, outputs, self.status, self._wall())
        if due:
            single = self._single_port
            by_role = self.buses.by_role
            for role, msg in due:
                msg.is_rx = False
                sent = (single if single is not None else by_role[role]).send(msg, now)
                if sent and record is not None:  # a dropped frame never was on the bus
                    record(msg)

    def _housekeeping(self, tick: int, now: float) -> None:
        eb = self.ecu_buses
        if eb is not None:
            feed = self._ecu_feed
            for port, role in eb.readers:
                port.drain(feed, now, role, None)  # the emulator reads (or drops) what the simulator sent
            if not eb.up:
                eb.poll(now)
        if not self.buses.up:
            self.buses.poll(now)
        if self.recorder is not None:
            self.recorder.flush_if_due(now)
        if self._reload_requested:
            self._start_reload()
        if self._reload_result is not None:
            self._finish_reload()
        frames = tick + 1  # on the wall-clock grid: skipped frames count, so these never drift or stall
        if frames >= self._next_refresh:
            self._next_refresh = frames - frames % self._status_refresh_every + self._status_refresh_every
            self._update_status()
        if frames >= self._next_beat:
            self._next_beat = frames - frames % self._beat_every + self._beat_every
            self._beat()
        if self._status_every and frames >= self._next_status:
            self._next_status = frames - frames % self._status_every + self._status_every
            if self.status_stream is not None:
                self.status_stream.write(self.status_line() + "\n")
                self.status_stream.flush()
        if not self._ready_sent:
            self._ready_sent = True
            self.notifier.ready(f"serving {self.buses.params.interface} {self.buses.params.channel}")
        if self._end_tick is not None and frames >= self._end_tick:
            self.loop.request_stop()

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

    def _ecu_send(self, tick: int) -> None:
        """Right after the wake-up, before the frame: the built-in ECU's command frames for ``tick``.

        Sent here rather than after the previous frame so that the frame reads them fresh even
        after the process was stalled (a real ECU keeps sending while the simulator is stalled).
        """
        ecu = self.ecu
        eb = self.ecu_buses
        if ecu is None or eb is None:
            return
        n = self._ecu_ticks
        if n == 0:
            ecu_tick: int | None = tick
        elif self.ecu_loop:
            ecu_tick = tick % n
            if ecu_tick < self._ecu_last and hasattr(ecu, "reset"):
                ecu.reset()  # the scenario starts again (even if the wrap tick was skipped): its schedules too
            self._ecu_last = ecu_tick
        else:
            ecu_tick = tick if tick < n else None
        if ecu_tick is None:
            return
        now = self.clock.now()
        by_role = eb.by_role
        for role, msg in ecu.frames_due(ecu_tick, self.frame_s):
            by_role[role].send(msg, now)

    def _beat(self) -> None:
        stats = self.loop.stats
        overruns = stats.overruns
        self.healthy = overruns - self._last_beat_overruns <= self.config.runtime.watchdog_max_overruns
        self._last_beat_overruns = overruns
        if self.healthy:
            self.notifier.watchdog()
        if self._gc_managed:
            gc.collect(1)

    # -- reload ------------------------------------------------------------

    def request_reload(self) -> None:
        """Reload the parameter file at the next frame boundary (async-signal safe)."""
        self._reload_requested = True

    def _start_reload(self) -> None:
        self._reload_requested = False
        if self._reload_thread is not None:
            LOG.warning("reload: one is already in progress; request ignored")
            return
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(1e-4)
        self._reload_thread = threading.Thread(target=self._prepare_reload, name="auxhil-reload", daemon=True)
        self._reload_thread.start()

    def _prepare_reload(self) -> None:
        try:
            new_config = load_config(self.config_path, self.overrides)
            if new_config.runtime.frame_s != self.config.runtime.frame_s:
                raise ConfigError(
                    [
                        f"runtime.frame_s: expected {self.config.runtime.frame_s} (a change needs a restart), "
                        f"but got {new_config.runtime.frame_s}"
                    ],
                    new_config.source,
                )
            new_plant = build_plant(new_config, "hil")
            if new_plant.output_names != self.plant.output_names:
                raise ConfigError(["<devices>: expected the same plant outputs, but the file changes them"])
            result: tuple[Config, Plant] | BaseException = (new_config, new_plant)
        except (AuxhilError, ValueError, TypeError, KeyError) as err:
            result = err
        with self._reload_lock:
            self._reload_result = result

    def _finish_reload(self) -> None:
        with self._reload_lock:
            result, self._reload_result = self._reload_result, None
        if self._reload_thread is not None:
            self._reload_thread.join()
            self._reload_thread = None
        sys.setswitchinterval(self._switch)
        if isinstance(result, BaseException):
            self.reloads_refused += 1
            LOG.error("reload refused, old parameters kept: %s", result)
            return
        assert result is not None
        new_config, new_plant = result
        _transfer_state(self.plant, new_plant)
        later = [s for s in RESTART_SECTIONS if new_config.raw.get(s) != self.config.raw.get(s)]
        self.plant = new_plant
        self.config = new_config
        self.reloads += 1
        LOG.warning("reloaded parameters from %s", new_config.source)
        if later:
            LOG.warning("reload: changes in %s take effect after a restart", ", ".join(later))

    # -- life cycle --------------------------------------------------------

    def start(self) -> None:
        """Open buses and the recorder; apply the real-time options."""
        if self._started:
            return
        self._started = True
        self.buses.open()
        opened = False
        try:
            if self.ecu_buses is not None:
                self.ecu_buses.open()
            if self.record_path is not None:
                from auxhil.bus.recorder import Recorder

                self.recorder = Recorder(self.record_path, max_bytes=self.record_max_bytes)
                self._record = self.recorder.record
            opened = True
        finally:
            if not opened:  # whatever stopped the start (also Ctrl-C): close what was opened
                self.close()
        apply_realtime(self.config.runtime)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._reload_thread is not None:  # stopped in the middle of a reload
            self._reload_thread.join(timeout=10)
            self._reload_thread = None
            sys.setswitchinterval(self._switch)
        if self._gc_managed:
            gc.enable()
            gc.unfreeze()
            self._gc_managed = False
        if self.ecu_buses is not None:
            self.ecu_buses.close()
        self.buses.close()
        self._record = None
        if self.recorder is not None:
            try:
                self.recorder.close()
            finally:
                self.recorder = None

    def _freeze_gc(self) -> None:
        if self.config.runtime.gc_freeze and not self._gc_managed:
            gc.collect()
            gc.freeze()
            gc.disable()
            self._gc_managed = True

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
            self._freeze_gc()
            self.loop.run()
        finally:
            self.notifier.stopping()
            for sig, handler in old.items():
                signal.signal(sig, handler)
            recorded = getattr(self.recorder, "frames", 0) if self.recorder is not None else 0
            self.close()
        result = self.result(recorded)
        LOG.info("%s", result.summary())
        if self.summary_stream is not None:
            self.summary_stream.write(result.summary() + "\n")
            self.summary_stream.flush()
        return result

    def result(self, recorded: int = 0) -> DaemonResult:
        return DaemonResult(
            stop_reason=self.loop.stop_reason,
            stats=self.loop.stats.snapshot(),
            sim_time_s=self.plant.time_s,
            bus={p.name: p.counters() for p in self.buses.ports},
            codec=_counters_dict(getattr(self.codec, "counters", None)),
            device_faults=dict(self.plant.counters.device_faults),
            reloads=self.reloads,
            reloads_refused=self.reloads_refused,
            recorded=int(recorded or 0),
            extra={"catchup_steps": self.catchup_steps, "resyncs": self.resyncs},
        )

    def _install_signals(self) -> dict[int, Any]:
        def stop(signum: int, _frame: FrameType | None) -> None:
            self.loop.request_stop()

        def hup(signum: int, _frame: FrameType | None) -> None:
            self.request_reload()

        old: dict[int, Any] = {}
        for sig, handler in ((signal.SIGTERM, stop), (signal.SIGINT, stop), (signal.SIGHUP, hup)):
            old[sig] = signal.signal(sig, handler)
        return old


def _discard(msg: can.Message, now: float, role: str) -> None:
    return None

