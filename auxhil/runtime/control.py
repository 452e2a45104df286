"""The control plane as a part of the daemon: the hub in the frame, the server beside it.

:class:`ControlOptions` is what ``auxhil run --control [HOST:]PORT`` and its
``--control-*`` flags resolve to, once, at start.  :class:`ControlPart`
builds the hub (a :class:`~auxhil.control.link.LinkedHub`, with the fault
catalogue, the parameter writer and the event sink) and the server in a
process of its own (:class:`~auxhil.control.link.ServerProcess`): the HTTP
and WebSocket server never holds this interpreter's lock, the frame only
writes its record to shared memory and drains the hub's queue.  The frame
loop touches only the hub, through :meth:`Hub.begin_frame` and
:meth:`Hub.end_frame`; a parameter write is built in a worker thread and
swapped in by the daemon's housekeeping at a frame boundary
(:class:`PlantSwap`), with the device states carried over as a SIGHUP reload
does.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auxhil.config import Config
from auxhil.control import (
    AppliedAt,
    ConfigPlantWriter,
    EventSink,
    FaultCatalogue,
    InputFaultCatalogue,
    JsonLinesSink,
)
from auxhil.control.link import LinkedHub, ServerProcess
from auxhil.errors import ConfigError
from auxhil.plant.plant import Plant
from auxhil.runtime.reloader import transfer_state

LOG = logging.getLogger(__name__)

#: how long a parameter write waits for the loop to take the new plant, s
SWAP_TIMEOUT_S = 5.0
#: the interpreter's switch interval while the server runs, s.  The server is in its own process, but
#: the link's threads (a command, an answer) and a parameter write's build run in this one: the frame
#: thread, waking while one of them runs Python, waits at most this long for the GIL instead of the
#: default 5 ms (three frames lost).  It stays above what the frame itself holds the GIL for (warm-up
#: 0.3 ms + compute, p99 under 0.5 ms), so that those threads never cut a frame short.
CONTROL_SWITCH_INTERVAL_S = 1e-3


@dataclass(frozen=True)
class ControlOptions:
    """Where and how the control server listens."""

    #: address to bind (loopback unless ``allow_remote``)
    host: str = "127.0.0.1"
    #: port, 0 = a free one
    port: int = 0
    #: file holding the token (None: a random token per start)
    token_file: Path | None = None
    #: permit a non-loopback bind
    allow_remote: bool = False
    #: further host names clients may use in the Host header
    allow_hosts: tuple[str, ...] = ()
    #: start the server (False: the hub alone, for in-process benches and scheduled faults)
    serve: bool = True


def parse_address(text: str) -> tuple[str, int]:
    """``"PORT"``, ``"HOST:PORT"`` or ``"[V6]:PORT"`` -> (host, port); HOST defaults to 127.0.0.1."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = "127.0.0.1", text
    host = host.strip("[]") or "127.0.0.1"
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535:
        raise ConfigError([f"--control: expected [HOST:]PORT with PORT in 0..65535, but got {text!r}"])
    return host, number


def server_cpus(frame_cpus: Sequence[int]) -> tuple[int, ...]:
    """The CPUs for the control server's process: the daemon's CPUs but the frame thread's.

    With ``runtime.cpu_affinity`` the frame thread has its core(s); the server
    then never runs there (where it would take the core the frame wakes on and
    leave it with cold caches).  () = no pinning: no affinity configured, or
    no other CPU left.
    """
    if not frame_cpus:
        return ()
    try:
        available = os.sched_getaffinity(0)
    except (OSError, AttributeError):
        return ()
    return tuple(sorted(available - set(frame_cpus)))


def server_priority(loop_priority: int) -> int:
    """The SCHED_FIFO priority of the control server's process: one below the loop's (0 = normal).

    With a real-time loop, the server runs ahead of everything else on the
    machine (a busy bench PC's other work, the clients), so a command reaches
    the loop's next frame boundary and the stream keeps its rate; the frame
    thread, one priority above it, always preempts it.
    """
    return max(0, loop_priority - 1)


def events_path_of(record: Path) -> Path:
    """``NAME.events.jsonl`` beside a record ``NAME.blf`` (``NAME.asc.gz`` too)."""
    name = record.name
    for suffix in reversed(record.suffixes):
        name = name[: -len(suffix)]
    return record.with_name(f"{name}.events.jsonl")


class PlantSwap:
    """A new plant handed from a writer thread to the loop's housekeeping, and the frame it took effect."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pending: tuple[Config, Plant, threading.Event, list[AppliedAt]] | None = None

    def offer(self, config: Config, plant: Plant) -> AppliedAt:
        """Called by the writer thread: wait until the loop runs on ``plant``."""
        done = threading.Event()
        box: list[AppliedAt] = []
        with self._lock:
            if self._pending is not None:
                raise ConfigError(["params: expected one parameter write at a time, but one is waiting"])
            self._pending = (config, plant, done, box)
        if not done.wait(SWAP_TIMEOUT_S):
            with self._lock:
                taken = self._pending is None or self._pending[1] is not plant
                self._pending = None if not taken else self._pending
            if not taken:
                raise ConfigError([f"params: expected the loop to take the new plant within {SWAP_TIMEOUT_S} s, "
                                   "but it did not (nothing changed)"])
            done.wait()
        return box[0]

    def take(self, old: Plant, next_tick: int) -> tuple[Config, Plant] | None:
        """Called at a frame boundary: the waiting plant with ``old``'s state, or None.

        ``next_tick`` is the loop's tick of the first frame on the new plant (the hub's ticks are the
        loop's: the plant's own step count falls behind it where frames were skipped).
        """
        if self._pending is None:
            return None
        with self._lock:
            pending, self._pending = self._pending, None
        if pending is None:
            return None
        config, plant, done, box = pending
        transfer_state(old, plant)
        box.append(AppliedAt(next_tick, plant.time_s))
        done.set()
        return config, plant


class ControlPart:
    """The hub and the server of one daemon run."""

    def __init__(
        self,
        options: ControlOptions,
        config: Config,
        output_names: tuple[str, ...],
        record: Path | None = None,
        catalogue: FaultCatalogue | None = None,
    ) -> None:
        self.options = options
        self.swap = PlantSwap()
        self.sink: EventSink = JsonLinesSink(events_path_of(record) if record is not None else None)
        self.writer = ConfigPlantWriter(config, self.swap.offer)
        self.hub = LinkedHub(
            config.runtime.frame_s,
            output_names,
            config.inputs.as_dict(),
            catalogue=catalogue if catalogue is not None else InputFaultCatalogue(config.inputs.as_dict()),
            params=self.writer,
            sink=self.sink,
        )
        self._switch: float | None = None  # the switch interval before the server started
        self.server: ServerProcess | None = None if not options.serve else ServerProcess(
            self.hub,
            host=options.host,
            port=options.port,
            token_file=options.token_file,
            allow_remote=options.allow_remote,
            allow_hosts=options.allow_hosts,
            cpus=server_cpus(config.runtime.cpu_affinity),
            priority=server_priority(config.runtime.realtime_priority),
        )

    def start(self, announce: Callable[[str], object] | None = None) -> None:
        """Bind and serve; ``announce`` gets the ``control: URL?token=...`` line."""
        if self.server is None:
            return
        self.server.start()
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, CONTROL_SWITCH_INTERVAL_S))
        line = f"control: {self.server.url_with_token}"
        LOG.info("control server listening on %s", self.server.url)
        if announce is not None:
            announce(line)

    def stop(self) -> None:
        if self.server is not None:
            self.server.stop()
            if self._switch is not None:
                sys.setswitchinterval(self._switch)
                self._switch = None
        close = getattr(self.sink, "close", None)
        if close is not None:
            close()


def status_dict(stats: Mapping[str, Any], buses: Mapping[str, Mapping[str, int]], codec: Any,
                healthy: bool, bus_up: bool) -> dict[str, Any]:
    """What ``GET /api/v1/status`` reports of the loop (built between frames)."""
    counters = getattr(codec, "counters", None)
    decoder = getattr(codec, "decoder", None)
    timed_out = sorted(getattr(decoder, "timed_out", ()) or ())
    return {
        "frame": dict(stats),
        "healthy": healthy,
        "bus_up": bus_up,
        "bus": {name: dict(c) for name, c in buses.items()},
        "codec": {k: v for k, v in vars(counters).items() if not isinstance(v, dict)} if counters is not None else {},
        "timeouts": timed_out,
    }
