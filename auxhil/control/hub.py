"""The loop-side hub: the only part of the control plane the frame loop touches.

The frame loop calls two methods per frame, at its boundaries, and neither
blocks or waits for a client::

    u = hub.begin_frame(tick, time_s, inputs)   # before the plant step
    outputs = plant.step(u)
    hub.end_frame(tick, time_s, u, outputs)     # after it (status=... when it changed)

:meth:`Hub.begin_frame` drains the bounded command queue (commands put
there by the server's threads) and returns the inputs with the active
overrides, stimuli and input-level faults applied: the caller's mapping
itself when nothing is active.  :meth:`Hub.end_frame` publishes a
:class:`Snapshot` by swapping one reference, books the frame into the
running captures and answers the commands applied in this frame.

Everything else is called by the server (any thread): it checks a request
completely (404 with the nearest names, 422 with the range, 400) before a
command is queued, so a bad request never reaches the loop.  A command
takes effect in the first frame that drains it; its answer carries that
frame's tick as ``applied_tick`` and comes after that frame is published.
A full queue refuses with :class:`~auxhil.control.errors.BusyError` (counted).

An input has at most one driver at a time, an override (a constant) or a
stimulus; the newest one replaces the one before.  Faults act after the
drivers, in the order they were injected.
"""

from __future__ import annotations

import collections
import itertools
import logging
import math
import threading
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass
from typing import Any, NamedTuple

from auxhil.control.capture import Capture, CaptureSpec, load_numpy
from auxhil.control.errors import BusyError, ControlError, MalformedRequestError, number, out_of_range, unknown
from auxhil.control.events import Event, EventSink
from auxhil.control.faults import EmptyCatalogue, FaultCatalogue, FaultEffect
from auxhil.control.params import AppliedAt, ParamWriter, check_changes, refusal
from auxhil.control.stimuli import Stimulus
from auxhil.errors import ConfigError
from auxhil.signals import INPUTS

LOG = logging.getLogger(__name__)

#: commands the queue holds; one more is refused with 503
QUEUE_SIZE = 64
#: events kept for ``GET /api/v1/events``
RECENT_EVENTS = 1000
#: captures that may exist at once (running and done)
MAX_CAPTURES = 8

Answer = dict[str, Any]


class Snapshot(NamedTuple):
    """What the loop published after a frame; never changed after publication."""

    #: the frame
    tick: int
    #: its simulated time, s
    time_s: float
    #: the inputs the plant stepped on (overrides, stimuli and faults applied)
    inputs: dict[str, float]
    #: the plant's outputs of the frame
    outputs: dict[str, float]
    #: the loop's status (frame statistics, bus counters, timeouts), as last given to end_frame
    status: Mapping[str, Any]


class ActiveView(NamedTuple):
    """What is active, as published by the loop whenever it changes."""

    overrides: dict[str, float]
    stimuli: tuple[dict[str, Any], ...]
    faults: tuple[dict[str, Any], ...]
    captures: tuple[Capture, ...]


@dataclass
class HubStats:
    """Counters of the hub (written by the loop, read by anyone)."""

    #: frames seen by begin_frame
    frames: int = 0
    #: commands applied in the loop
    commands: int = 0
    #: commands refused because the queue was full
    rejected_full: int = 0
    #: commands whose caller gave up before the loop took them (cancelled, never applied)
    cancelled: int = 0
    #: events emitted
    events: int = 0


class _Command:
    __slots__ = ("apply", "future", "source")

    def __init__(self, apply: Callable[[int, float, Mapping[str, float]], Answer], source: str) -> None:
        self.apply = apply
        self.source = source
        self.future: Future[Answer] = Future()


class _Driver:
    """A stimulus driving an input, from the time of its first frame."""

    __slots__ = ("end_s", "id", "stimulus", "t0")

    def __init__(self, sid: str, stimulus: Stimulus, t0: float) -> None:
        self.id = sid
        self.stimulus = stimulus
        self.t0 = t0
        self.end_s = math.inf if stimulus.duration_s is None else t0 + stimulus.duration_s


class _ActiveFault:
    __slots__ = ("applied_tick", "args", "effect", "end_s", "engaged", "id", "name")

    def __init__(self, fid: str, name: str, args: dict[str, Any], effect: FaultEffect, duration_s: float | None,
                 tick: int, time_s: float) -> None:
        self.id = fid
        self.name = name
        self.args = args
        self.effect = effect
        self.applied_tick = tick
        self.end_s = math.inf if duration_s is None else time_s + duration_s
        self.engaged = False


class Hub:
    """Command queue, published snapshot, overrides, stimuli, faults, captures and events.

    ``frame_s`` is the frame (captures count samples by it), ``output_names``
    the plant's outputs, ``defaults`` the value of every input the frame does
    not name (``config.inputs.as_dict()``).  The seams: ``catalogue`` (the
    faults), ``params`` (parameter writes; None refuses them), ``sink``
    (where events go besides :attr:`recent`).
    """

    def __init__(
        self,
        frame_s: float,
        output_names: Sequence[str],
        defaults: Mapping[str, float],
        catalogue: FaultCatalogue | None = None,
        params: ParamWriter | None = None,
        sink: EventSink | None = None,
        queue_size: int = QUEUE_SIZE,
    ) -> None:
        load_numpy()  # before the first frame: the captures' buffers are numpy's
        self.frame_s = frame_s
        self.output_names = tuple(output_names)
        self.defaults = dict(defaults)
        self.catalogue = catalogue if catalogue is not None else EmptyCatalogue()
        self.params = params
        self.sink = sink
        self.queue_size = queue_size
        self.stats = HubStats()
        #: the latest published frame (None before the first)
        self.snapshot: Snapshot | None = None
        #: what is active (replaced, never changed, by the loop)
        self.view = ActiveView({}, (), (), ())
        #: the latest events with their sequence numbers
        self.recent: collections.deque[tuple[int, Event]] = collections.deque(maxlen=RECENT_EVENTS)
        self._queue: collections.deque[_Command] = collections.deque()
        self._answers: list[tuple[Future[Answer], Answer | ControlError]] = []
        self._status: Mapping[str, Any] = {}
        self._ids = itertools.count(1)
        self._emit_lock = threading.Lock()
        # loop-side state: only the frame loop touches these
        self._drivers: dict[str, float | _Driver] = {}
        self._faults: list[_ActiveFault] = []
        self._captures: dict[str, Capture] = {}
        self._sampling: list[Capture] = []
        self._active = False

    # -- the frame loop's side ---------------------------------------------

    def begin_frame(self, tick: int, time_s: float, inputs: Mapping[str, float]) -> Mapping[str, float]:
        """At the start of a frame: apply queued commands; the inputs with overrides applied."""
        self.stats.frames += 1
        if self._queue:
            self._drain(tick, time_s, inputs)
        if not self._active:
            return inputs
        u = dict(inputs)
        expired = False
        for name, driver in self._drivers.items():
            if driver.__class__ is float:
                u[name] = driver
            else:
                d: _Driver = driver  # type: ignore[assignment]
                if time_s >= d.end_s:
                    expired = True
                    continue
                u[name] = d.stimulus.value(time_s - d.t0)
        for fault in self._faults:
            if time_s >= fault.end_s:
                expired = True
                continue
            if not fault.engaged:
                fault.engaged = True
                fault.effect.engage(tick, time_s, u)
            fault.effect.apply(time_s, u)
        if expired:
            self._expire(tick, time_s)
        return u

    def end_frame(
        self,
        tick: int,
        time_s: float,
        inputs: Mapping[str, float],
        outputs: Mapping[str, float],
        status: Mapping[str, Any] | None = None,
    ) -> None:
        """After the plant step: publish the frame, book it into the captures, answer the commands.

        ``status`` is the loop's status mapping; None keeps the last one given
        (pass a new mapping when it changed, e.g. at each status refresh).
        """
        if status is not None:
            self._status = status
        self._publish(tick, time_s, inputs, outputs)
        if self._sampling:
            for cap in self._sampling:
                cap.sample(tick, time_s, inputs, outputs)
            if any(c.state == "done" for c in self._sampling):
                self._sampling = [c for c in self._sampling if c.state != "done"]
        if self._answers:
            answers, self._answers = self._answers, []
            for future, answer in answers:
                if isinstance(answer, ControlError):
                    future.set_exception(answer)
                else:
                    future.set_result(answer)

    def _publish(self, tick: int, time_s: float, inputs: Mapping[str, float], outputs: Mapping[str, float]) -> None:
        """Make the frame readable (here: swap the snapshot; copies, so the loop may reuse its own dicts)."""
        self.snapshot = Snapshot(tick, time_s, dict(inputs), dict(outputs), self._status)

    def _drain(self, tick: int, time_s: float, inputs: Mapping[str, float]) -> None:
        queue = self._queue
        for _ in range(len(queue)):
            cmd = queue.popleft()
            if not cmd.future.set_running_or_notify_cancel():
                self.stats.cancelled += 1
                continue
            try:
                answer: Answer | ControlError = cmd.apply(tick, time_s, inputs)
            except ControlError as err:  # the state changed between the check and the frame (an expired id)
                answer = err
            self.stats.commands += 1
            self._answers.append((cmd.future, answer))
        self._changed()

    def _expire(self, tick: int, time_s: float) -> None:
        for name, driver in list(self._drivers.items()):
            if isinstance(driver, _Driver) and time_s >= driver.end_s:
                del self._drivers[name]
                self._emit(tick, time_s, "timer", "stimulus_stop", {"id": driver.id, "signal": name})
        for fault in [f for f in self._faults if time_s >= f.end_s]:
            self._faults.remove(fault)
            if fault.engaged:
                fault.effect.release(tick, time_s)
            self._emit(tick, time_s, "timer", "fault_clear", {"id": fault.id, "fault": fault.name})
        self._changed()

    def _changed(self) -> None:
        self._active = bool(self._drivers or self._faults)
        overrides = {n: d for n, d in self._drivers.items() if isinstance(d, float)}
        stimuli = tuple(
            {"id": d.id, "signal": n, "kind": d.stimulus.kind, "args": _public(d.stimulus.args),
             "duration_s": d.stimulus.duration_s, "t0_s": d.t0}
            for n, d in self._drivers.items() if isinstance(d, _Driver)
        )
        faults = tuple(
            {"id": f.id, "fault": f.name, "args": f.args, "applied_tick": f.applied_tick} for f in self._faults
        )
        self.view = ActiveView(overrides, stimuli, faults, tuple(self._captures.values()))

    def _emit(self, tick: int, time_s: float, source: str, kind: str, args: dict[str, Any]) -> None:
        # the loop emits, and so does a parameter write's worker thread: one sequence for both
        event = Event(tick, time_s, source, kind, args)
        with self._emit_lock:
            self.stats.events += 1
            self.recent.append((self.stats.events, event))
            if self.sink is not None:
                self.sink.emit(event)

    # -- the server's side: check, then queue ---------------------------------

    def submit(self, apply: Callable[[int, float, Mapping[str, float]], Answer], source: str = "api") -> Future[Answer]:
        """Queue a command for the next frame; :class:`BusyError` (503) if the queue is full."""
        if len(self._queue) >= self.queue_size:
            self.stats.rejected_full += 1
            raise BusyError(f"expected room in the command queue, but all {self.queue_size} places are taken",
                       path="queue")
        cmd = _Command(apply, source)
        self._queue.append(cmd)
        return cmd.future

    def wait(self, future: Future[Answer], timeout_s: float = 2.0) -> Answer:
        """Block until the loop answered ``future`` (for synchronous callers); BusyError after ``timeout_s``."""
        try:
            return future.result(timeout_s)
        except FutureTimeout as err:
            if future.cancel():
                raise BusyError(f"expected the frame loop to take the command within {timeout_s} s, but it did not",
                           path="queue") from err
            return future.result()

    def current_inputs(self) -> dict[str, float]:
        """The inputs of the latest published frame, defaults for those it did not name."""
        snap = self.snapshot
        return {**self.defaults, **(snap.inputs if snap is not None else {})}

    def override(self, name: Any, value: Any, source: str = "api") -> Future[Answer]:
        """Hold input ``name`` at ``value`` from the next frame until released."""
        sig = _input(name)
        v = number("value", value)
        if not sig.minimum <= v <= sig.maximum:
            raise out_of_range("value", v, sig.minimum, sig.maximum, sig.unit)

        def apply(tick: int, time_s: float, inputs: Mapping[str, float]) -> Answer:
            self._drivers[sig.name] = v
            self._emit(tick, time_s, source, "override", {"name": sig.name, "value": v})
            return {"applied_tick": tick, "name": sig.name, "value": v}

        return self.submit(apply, source)

    def release(self, name: Any, source: str = "api") -> Future[Answer]:
        """Release the override of ``name`` (404 if it has none)."""
        sig = _input(name)
        if sig.name not in self.view.overrides:
            raise unknown("overridden inputs", sig.name, self.view.overrides)

        def apply(tick: int, time_s: float, inputs: Mapping[str, float]) -> Answer:
            if not isinstance(self._drivers.get(sig.name), float):
                raise unknown("overridden inputs", sig.name, [n for n, d in self._drivers.items()
                                                               if isinstance(d, float)])
            del self._drivers[sig.name]
            self._emit(tick, time_s, source, "release", {"name": sig.name})
            return {"applied_tick": tick, "name": sig.name}

        return self.submit(apply, source)

    def start_stimulus(self, stimulus: Stimulus, source: str = "api") -> Future[Answer]:
        """Drive ``stimulus.signal`` from the next frame (built by :func:`~auxhil.control.stimuli.build_stimulus`)."""
        sid = f"s{next(self._ids)}"

        def apply(tick: int, time_s: float, inputs: Mapping[str, float]) -> Answer:
            self._drivers[stimulus.signal] = _Driver(sid, stimulus, time_s)
            self._emit(tick, time_s, source, "stimulus", {
                "id": sid, "signal": stimulus.signal, "kind": stimulus.kind, "args": _public(stimulus.args),
                "duration_s": stimulus.duration_s,
            })
            return {"applied_tick": tick, "id": sid, "time_s": time_s}

        return self.submit(apply, source)

    def stop_stimulus(self, sid: str, source: str = "api") -> Future[Answer]:
        ids = [s["id"] for s in self.view.stimuli]
        if sid not in ids:
            raise unknown("active stimuli", sid, ids, path="id")

        def apply(tick: int, time_s: float, inputs: Mapping[str, float]) -> Answer:
            for name, d in self._drivers.items():
                if isinstance(d, _Driver) and d.id == sid:
                    del self._drivers[name]
                    self._emit(tick, time_s, source, "stimulus_stop", {"id": sid, "signal": name})
                    return {"applied_tick": tick, "id": sid}
            raise unknown("active stimuli", sid, ids, path="id")

        return self.submit(apply, source)

    def inject(self, fault: Any, args: Any = None, duration_s: Any = None, source: str = "api") -> Future[Answer]:
        """Inject a catalogue fault from the next frame; ``duration_s`` None = until cleared."""
        spec, resolved, effect = self.catalogue.build(fault, args)
        duration = None if duration_s is None else number("duration_s", duration_s)
        if duration is not None and duration <= 0:
            raise out_of_range("duration_s", duration, 0.0, math.inf, "s")
        fid = f"f{next(self._ids)}"

        def apply(tick: int, time_s: float, inputs: Mapping[str, float]) -> Answer:
            self._faults.append(_ActiveFault(fid, spec.name, resolved, effect, duration, tick, time_s))
            self._emit(tick, time_s, source, "fault",
                       {"id": fid, "fault": spec.name, "args": resolved, "duration_s": duration})
            return {"applied_tick": tick, "id": fid}

        return self.submit(apply, source)

    def clear(self, fid: str, source: str = "api") -> Future[Answer]:
        ids = [f["id"] for f in self.view.faults]
        if fid not in ids:
            raise unknown("active faults", fid, ids, path="id")

        def apply(tick: int, time_s: float, inputs: Mapping[str, float]) -> Answer:
            for fault in self._faults:
                if fault.id == fid:
                    self._faults.remove(fault)
                    if fault.engaged:
                        fault.effect.release(tick, time_s)
                    self._emit(tick, time_s, source, "fault_clear", {"id": fid, "fault": fault.name})
                    return {"applied_tick": tick, "id": fid}
            raise unknown("active faults", fid, ids, path="id")

        return self.submit(apply, source)

    def start_capture(self, spec: CaptureSpec, source: str = "api") -> Future[Answer]:
        """Start a capture (built by :func:`~auxhil.control.capture.build_capture`); first sample next frame."""
        if len(self.view.captures) >= MAX_CAPTURES:
            raise BusyError(f"expected at most {MAX_CAPTURES} captures, but there are {len(self.view.captures)}: "
                       "delete one", path="captures")
        cap = Capture(f"c{next(self._ids)}", spec, self.output_names)

        def apply(tick: int, time_s: float, inputs: Mapping[str, float]) -> Answer:
            self._captures[cap.id] = cap
            self._sampling.append(cap)
            return {"applied_tick": tick, "id": cap.id}

        return self.submit(apply, source)

    def capture(self, cid: str) -> Capture:
        for cap in self.view.captures:
            if cap.id == cid:
                return cap
        raise unknown("captures", cid, [c.id for c in self.view.captures], path="id")

    def delete_capture(self, cid: str, source: str = "api") -> Future[Answer]:
        cap = self.capture(cid)

        def apply(tick: int, time_s: float, inputs: Mapping[str, float]) -> Answer:
            self._captures.pop(cap.id, None)
            if cap in self._sampling:
                self._sampling.remove(cap)
            return {"applied_tick": tick, "id": cap.id}

        return self.submit(apply, source)

    def write_params(self, body: Any, source: str = "api") -> Answer:
        """Check and apply parameter changes through the writer (blocking; off the frame loop)."""
        if self.params is None:
            raise unknown("parameter keys", next(iter(body), "") if isinstance(body, Mapping) else "", (),
                          path="params")
        changes = check_changes(body, self.params.keys())
        try:
            applied: AppliedAt = self.params.write(changes)
        except ConfigError as err:
            raise refusal(err) from err
        self._emit(applied.tick, applied.time_s, source, "params", dict(changes))
        return {"applied_tick": applied.tick, "time_s": applied.time_s}

    def events_since(self, seq: int) -> list[dict[str, Any]]:
        return [{"seq": n, **e.as_dict()} for n, e in list(self.recent) if n > seq]

    def status(self) -> dict[str, Any]:
        """Frame, loop status, hub counters and everything active (for ``GET /api/v1/status``)."""
        snap = self.snapshot
        view = self.view
        st = self.stats
        return {
            "tick": None if snap is None else snap.tick,
            "time_s": None if snap is None else snap.time_s,
            "loop": dict(self._status),
            "control": {
                "frames": st.frames, "commands": st.commands, "rejected_full": st.rejected_full,
                "cancelled": st.cancelled, "events": st.events, "queued": len(self._queue),
                "queue_size": self.queue_size,
            },
            "overrides": dict(view.overrides),
            "stimuli": list(view.stimuli),
            "faults": list(view.faults),
            "captures": [c.status() for c in view.captures],
        }


def _input(name: Any) -> Any:
    if not isinstance(name, str):
        raise MalformedRequestError(f"name: expected an input name, but got {name!r}", path="name")
    if name not in INPUTS:
        raise unknown("plant inputs", name, INPUTS)
    return INPUTS[name]


def _public(args: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in args.items() if k != "phase_rad"}
