"""The receive side: frames in -> plant inputs, with timeouts and counters.

:meth:`Decoder.feed` never raises.  What it does with each kind of frame,
each counted in :class:`CodecCounters`:

* error frame: counted, ignored;
* remote frame (any id): counted, ignored;
* CAN FD frames (any id) are counted too (``fd_frames``), whatever happens to them next;
* an id no mapped message has on that bus role: counted (``unknown_id``), ignored;
* CAN FD frame for a classic message: counted (``fd_on_classic``), ignored;
* wrong data length, or a DLC that is not the data's length (a classic frame
  with DLC 9-15 claims 8 bytes and is refused): counted (``wrong_length``), ignored;
* a frame whose alive counter did not change since the previous one: counted
  (``stale_alive``), its values ignored and it does not refresh the timeout
  (a frozen counter therefore times out like a silent sender);
* a decoded value outside the DBC range or the input's physical range:
  clamped to the nearer limit, counted (``clamped``) and flagged in the
  diagnostics message;
* anything else that goes wrong while decoding: counted (``decode_errors``).

:meth:`Decoder.inputs` gives the newest value of every input, or its
fallback once its message is older than its timeout.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from math import isfinite
from typing import Any

import can

from auxhil.bus.e2e import Checker
from auxhil.bus.e2ewire import E2EMonitor
from auxhil.bus.ldfmap import rx_layout
from auxhil.bus.resolve import InputSpec, RxSpec
from auxhil.signals import InRangeInputs

LOG = logging.getLogger(__name__)

#: input whose message's age becomes ``alternator_lin_age_s``
LIN_SETPOINT_INPUT = "alternator_setpoint_v"
LIN_AGE_INPUT = "alternator_lin_age_s"

#: DiagFlags bits
DIAG_INPUT_CLAMPED = 1
DIAG_OUTPUT_REPLACED = 2
DIAG_MALFORMED = 4
DIAG_UNKNOWN_ID = 8

#: at most one warning of a kind per this many seconds
LOG_EVERY_S = 10.0


@dataclass
class CodecCounters:
    """What the codec saw and did, by kind."""

    #: frames handed to :meth:`Decoder.feed`
    frames: int = 0
    #: frames decoded into inputs
    accepted: int = 0
    #: ids no mapped message has on that bus role
    unknown_id: int = 0
    #: wrong data length for the id
    wrong_length: int = 0
    #: remote frames (any id)
    remote: int = 0
    #: error frames
    error_frames: int = 0
    #: CAN FD frames (any id, accepted or not)
    fd_frames: int = 0
    #: CAN FD frames for a classic message
    fd_on_classic: int = 0
    #: other decode failures (non-finite float signal, bad multiplexer, ...)
    decode_errors: int = 0
    #: frames whose alive counter did not change (ignored)
    stale_alive: int = 0
    #: decoded input values clamped to the DBC or physical range
    clamped: int = 0
    #: non-finite outputs replaced before encoding
    non_finite_outputs: int = 0
    #: output values clamped to what their signal can carry
    output_clamped: int = 0
    #: messages encoded by the simulator's scheduler
    sent: int = 0
    #: input name -> times it was clamped
    clamped_by_input: dict[str, int] = field(default_factory=dict)

    @property
    def malformed(self) -> int:
        """Wrong-length plus undecodable frames."""
        return self.wrong_length + self.decode_errors

    def summary(self) -> str:
        """One line of the counters, for logs and exit summaries."""
        return (
            f"frames {self.frames}, accepted {self.accepted}, unknown id {self.unknown_id}, wrong length "
            f"{self.wrong_length}, remote {self.remote}, error {self.error_frames}, fd {self.fd_frames}, "
            f"fd-on-classic {self.fd_on_classic}, decode errors {self.decode_errors}, stale alive {self.stale_alive}, "
            f"clamped {self.clamped}, non-finite outputs {self.non_finite_outputs}, sent {self.sent}"
        )


class DiagFlags:
    """The DiagFlags bits raised since the diagnostics message last went out (shared by both sides)."""

    __slots__ = ("bits",)

    def __init__(self) -> None:
        self.bits = 0

    def take(self) -> int:
        """The bits, cleared."""
        bits, self.bits = self.bits, 0
        return bits


class _Slot:
    """The running state of one input."""

    __slots__ = (
        "bit",
        "factor",
        "fallback",
        "has_value",
        "hi",
        "hold",
        "lo",
        "name",
        "rx",
        "timed_out",
        "timeout_s",
        "value",
    )

    def __init__(self, spec: InputSpec, rx: _Rx) -> None:
        self.name = spec.name
        self.factor = spec.factor
        self.lo = spec.lo
        self.hi = spec.hi
        self.bit = spec.bit
        self.timeout_s = spec.timeout_s
        self.fallback = spec.fallback
        self.hold = spec.hold
        self.value = spec.fallback
        self.has_value = False
        self.timed_out = True
        self.rx = rx


class _Rx:
    """The running state of one received message."""

    __slots__ = ("alive", "e2e", "fresh_s", "is_fd", "last_alive", "layout", "length", "message", "slots", "spec")

    def __init__(self, spec: RxSpec) -> None:
        self.spec = spec
        self.message = spec.message
        self.alive = spec.alive
        self.length = int(spec.message.length)
        self.is_fd = bool(spec.message.is_fd)
        #: the alive counter (if any) first, then the inputs' signals
        names = ([spec.alive] if spec.alive else []) + [s.signal for s in spec.slots]
        self.layout = rx_layout(spec, names)
        self.slots = [_Slot(s, self) for s in spec.slots]
        #: the E2E checker of a protected message (a failed frame is not used); None = unprotected
        self.e2e: Checker | None = None
        self.last_alive: float | None = None
        self.fresh_s: float | None = None


class Decoder:
    """Decodes the received messages of ``commands`` into the inputs, in ``commands``' input order."""

    def __init__(
        self,
        commands: Sequence[RxSpec],
        counters: CodecCounters | None = None,
        diag: DiagFlags | None = None,
    ) -> None:
        self.counters = counters if counters is not None else CodecCounters()
        self.diag = diag if diag is not None else DiagFlags()
        self._by_role: dict[str, dict[int, _Rx]] = {}
        rxs = [_Rx(spec) for spec in commands]
        for rx in rxs:
            self._by_role.setdefault(rx.spec.role, {})[rx.spec.key] = rx
        self._slots = sorted((s for rx in rxs for s in rx.slots), key=lambda s: s.bit)
        self.input_names: tuple[str, ...] = tuple(s.name for s in self._slots)
        self._lin_rx = next((s.rx for s in self._slots if s.name == LIN_SETPOINT_INPUT), None)
        self._t0: float | None = None
        self._next_log = 0.0
        self._next_summary = LOG_EVERY_S
        self._last_seen: tuple[int, ...] = (0,) * 9
        self._dirty = True
        self._cache: dict[str, float] = {}
        self._valid_from = math.inf
        self._valid_until = -math.inf
        #: bit i set = i-th input timed out (:attr:`input_names` order)
        self.timeout_flags: int = sum(s.bit for s in self._slots)
        #: names of the inputs timed out at the last :meth:`inputs` call
        self.timed_out: frozenset[str] = frozenset(self.input_names)
        #: the E2E checkers of the protected messages (:meth:`check_e2e`); None = none
        self.e2e: E2EMonitor | None = None
        #: s; the time of the latest :meth:`inputs` call (NaN before the first)
        self.now_s = math.nan

    # -- introspection --

    def receive_filters(self, role: str) -> list[dict[str, Any]]:
        """python-can ``can_filters`` for the ids subscribed on ``role`` (so the kernel drops the rest)."""
        out = []
        for rx in self._by_role.get(role, {}).values():
            ext = bool(rx.message.is_extended_frame)
            out.append({"can_id": rx.message.frame_id, "can_mask": 0x1FFFFFFF if ext else 0x7FF, "extended": ext})
        return out

    def check_e2e(self, monitor: E2EMonitor) -> None:
        """Check the received messages ``monitor`` has checkers for before their frames are used."""
        self.e2e = monitor
        checkers: dict[str, Checker] = monitor.checkers
        for table in self._by_role.values():
            for rx in table.values():
                rx.e2e = checkers.get(rx.message.name)

    def timeout_bit(self, name: str) -> int:
        """The bit of input ``name`` in :attr:`timeout_flags`."""
        for s in self._slots:
            if s.name == name:
                return s.bit
        raise KeyError(name)

    # -- receive --

    def feed(self, msg: can.Message, now_s: float, role: str = "main") -> None:
        """Decode one received frame at time ``now_s``; never raises (see the module doc)."""
        c = self.counters
        c.frames += 1
        try:
            if self._t0 is None:
                self._t0 = now_s
            rx = self._accept(msg, role)
            if rx is None or (rx.e2e is not None and not rx.e2e.check(msg.data, now_s).usable):
                return
            values = rx.layout.unpack(msg.data)
            i = 0
            if rx.alive is not None:
                counter = values[0]
                if counter == rx.last_alive:
                    c.stale_alive += 1
                    return
                rx.last_alive = counter
                i = 1
            self._store(rx, values, i)
            rx.fresh_s = now_s
            c.accepted += 1
            if not self._dirty:
                # the common case, inputs that have not timed out: their new values go straight into
                # the cached result (the cached earliest expiry stays valid: it can only move later)
                cache = self._cache
                for slot in rx.slots:
                    if slot.timed_out:
                        self._dirty = True  # back from a timeout: flags and fallbacks change
                        break
                    cache[slot.name] = slot.value
        except Exception:  # the receive path must never stop the loop
            c.decode_errors += 1
            self.diag.bits |= DIAG_MALFORMED
            if now_s >= self._next_log:
                self._next_log = now_s + LOG_EVERY_S
                LOG.warning("undecodable frame %r (%d so far)", msg, c.decode_errors, exc_info=True)

    def _accept(self, msg: can.Message, role: str) -> _Rx | None:
        """The message state for ``msg``, or None (counted) when the frame is refused before decoding."""
        c = self.counters
        if msg.is_error_frame:
            c.error_frames += 1
            return None
        if msg.is_remote_frame:
            c.remote += 1
            return None
        if msg.is_fd:
            c.fd_frames += 1
        table = self._by_role.get(role)
        rx = table.get((msg.arbitration_id << 1) | (1 if msg.is_extended_id else 0)) if table else None
        if rx is None:
            c.unknown_id += 1
            self.diag.bits |= DIAG_UNKNOWN_ID
            return None
        if msg.is_fd and not rx.is_fd:
            c.fd_on_classic += 1
            return None
        data = msg.data
        if data is None or len(data) != rx.length or msg.dlc != rx.length:  # also a classic frame with DLC 9-15
            c.wrong_length += 1
            self.diag.bits |= DIAG_MALFORMED
            return None
        return rx

    def _store(self, rx: _Rx, values: list[float], i: int) -> None:
        """The decoded ``values`` (from position ``i``) into the slots, scaled and clamped."""
        for slot in rx.slots:
            v = values[i] * slot.factor
            i += 1
            if not isfinite(v):
                self.counters.decode_errors += 1
                self.diag.bits |= DIAG_MALFORMED
                continue
            if v < slot.lo:
                v = slot.lo
                self._clamped(slot)
            elif v > slot.hi:
                v = slot.hi
                self._clamped(slot)
            slot.value = v
            slot.has_value = True

    def _clamped(self, slot: _Slot) -> None:
        c = self.counters
        c.clamped += 1
        c.clamped_by_input[slot.name] = c.clamped_by_input.get(slot.name, 0) + 1
        self.diag.bits |= DIAG_INPUT_CLAMPED

    def _log_counters(self, now_s: float) -> None:
        """At most every ``LOG_EVERY_S``: a warning when frames were refused or values clamped since the last."""
        self._next_summary = now_s + LOG_EVERY_S
        c = self.counters
        seen = (c.unknown_id, c.wrong_length, c.remote, c.error_frames, c.fd_on_classic, c.decode_errors,
                c.stale_alive, c.clamped, c.non_finite_outputs)
        if seen != self._last_seen:
            if any(a != b for a, b in zip(seen[1:], self._last_seen[1:])):
                LOG.warning("receive path: %s", c.summary())
            else:  # only unrelated ids: normal on a shared bus
                LOG.debug("receive path: %s", c.summary())
            self._last_seen = seen

    # -- inputs --

    def inputs(self, now_s: float) -> InRangeInputs:
        """The newest value of every input at ``now_s``, timeouts applied.

        Recomputed only when a frame was accepted since the last call or a
        timeout may have expired; otherwise a copy of the last result.
        """
        if self._t0 is None:
            self._t0 = now_s
        self.now_s = now_s
        if self._dirty or not (self._valid_from <= now_s <= self._valid_until):
            self._recompute(now_s)
        out = InRangeInputs(self._cache)  # in range: _store clamps, the fallbacks are checked at load
        if now_s >= self._next_summary:
            self._log_counters(now_s)
        lin = self._lin_rx
        if lin is not None:
            since = lin.fresh_s if lin.fresh_s is not None else self._t0
            age = now_s - since
            out[LIN_AGE_INPUT] = float(age) if age > 0.0 else 0.0  # a float even for integer times
        return out

    def _recompute(self, now_s: float) -> None:
        out: dict[str, float] = {}
        flags = 0
        changed = False
        until = math.inf
        for slot in self._slots:
            fresh = slot.rx.fresh_s
            if fresh is None or now_s - fresh > slot.timeout_s:
                flags |= slot.bit
                if not slot.timed_out:
                    slot.timed_out = True
                    changed = True
                out[slot.name] = slot.value if (slot.hold and slot.has_value) else slot.fallback
            else:
                if slot.timed_out:
                    slot.timed_out = False
                    changed = True
                out[slot.name] = slot.value
                until = min(until, fresh + slot.timeout_s)
        if changed:
            self.timed_out = frozenset(s.name for s in self._slots if s.timed_out)
            if self.timed_out and now_s >= self._next_log:
                self._next_log = now_s + LOG_EVERY_S
                LOG.info("inputs timed out: %s", ", ".join(sorted(self.timed_out)))
        self.timeout_flags = flags
        self._cache = out
        self._dirty = False
        self._valid_from = now_s
        self._valid_until = until
