"""python-can buses for the daemon: open from configuration, drain, send, survive failures.

One :class:`BusPort` per physical interface.  The codec's roles (``main``
and, when the LIN frames travel separately, ``lin``) map onto ports; when
``bus.lin_interface`` is null both roles share the main port, and a frame
read there is handed to the codec as ``lin`` when its id is one of the LIN
role's subscribed ids, else as ``main``.

Receive filters
    Where python-can applies every receive filter in the kernel
    (:data:`KERNEL_FILTERED_INTERFACES`: SocketCAN), the port opens its bus
    with the codec's receive filters (``codec.receive_filters(role)``) and
    the rest of the traffic never reaches Python.  Every other interface is
    opened without filters: python-can would filter there in software (or,
    for some adapters, in hardware only for some filter sets), and its
    software filter makes ``recv(timeout=0)`` report an empty queue after the
    first unmatched frame, which would starve the drain under a flood.  The
    codec then drops and counts the unknown ids itself.

Receive
    :meth:`BusPort.drain` reads at most ``bus.drain_max_frames`` frames per
    frame with ``recv(timeout=0)``, and for at most
    :attr:`BusPort.drain_budget_s` (the daemon sets a quarter of its frame).
    A flood beyond either bound is not left to pile up: what is still queued
    is read and dropped (counted, ``rx_dropped``) for at most the same time
    again, so that the cycle times hold and the commands read are fresh.

Send failures (documented behaviour)
    A failed ``send`` (full transmit queue, interface down) is retried at
    once up to ``bus.send_retries`` times; if it still fails the message is
    **dropped** and counted (``send_failures``, ``dropped``): the next cycle
    carries a fresh value, so a stale retry later would only add load.  Never
    fatal.  After ``bus.lost_after_failures`` consecutive failed sends, or a
    receive error of the interface (:data:`BUS_EXCEPTIONS`: python-can's
    errors, OS errors, and the RuntimeError/AttributeError a closed or
    broken interface raises), it counts as *lost*.  Any other receive error
    (one malformed UDP packet) is counted (``recv_garbage``) and skipped:
    the interface stays.

Lost interface
    The bus is shut down and reopened in :meth:`BusPort.poll` (called between
    frames) after ``bus.reopen_backoff_s``, doubling after every failed
    attempt up to ``bus.reopen_backoff_max_s``.  Meanwhile the frames go on:
    the plant keeps stepping, nothing is received and sends are dropped and
    counted.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any

import can

from auxhil.errors import BusError
from auxhil.runtime.busparams import BusParams, require_fd

LOG = logging.getLogger(__name__)

#: opens a bus from python-can keyword arguments (tests inject doubles)
Opener = Callable[..., can.BusABC]

#: exceptions python-can interfaces raise when the interface fails (open, send, receive: it counts as lost)
BUS_EXCEPTIONS: tuple[type[BaseException], ...] = (can.CanError, OSError, ValueError, RuntimeError, AttributeError)
#: receive errors of the interface itself (lost); any other receive error is one bad packet (skipped)
RECV_LOST_EXCEPTIONS: tuple[type[BaseException], ...] = (can.CanError, OSError, RuntimeError, AttributeError)


def _default_opener(**kwargs: Any) -> can.BusABC:
    return can.Bus(**kwargs)


#: python-can interfaces that apply every receive filter in the kernel, never in software
KERNEL_FILTERED_INTERFACES = frozenset({"socketcan"})


def filters_natively(interface: str) -> bool:
    """True when python-can's ``interface`` applies receive filters below Python (see the module notes)."""
    return interface in KERNEL_FILTERED_INTERFACES


class BusPort:
    """One python-can bus with failure accounting and reopen-with-backoff."""

    def __init__(
        self,
        name: str,
        interface: str,
        channel: str,
        params: BusParams,
        filters: list[dict[str, Any]] | None = None,
        opener: Opener | None = None,
        timer: Callable[[], float] = time.perf_counter,
        label: str | None = None,
    ) -> None:
        self.name = name
        #: how the log names this port (``name``; the ECU emulator's ports say whose they are)
        self.label = label or name
        self.interface = interface
        self.channel = channel
        self.params = params
        self.filters = filters or None
        self.opener = opener or _default_opener
        self.bus: can.BusABC | None = None
        #: whether the open bus filters natively (see the module notes)
        self.kernel_filtered = False
        #: frames received, sent, failed send attempts, messages dropped unsent
        self.received = 0
        self.sent = 0
        self.send_failures = 0
        self.dropped = 0
        #: receive errors, times the interface was lost, reopen attempts, successful reopens
        self.recv_errors = 0
        #: receive errors that were one bad packet (skipped, the interface kept), frames read and dropped
        #: because the drain's count or time bound was reached
        self.recv_garbage = 0
        self.rx_dropped = 0
        #: most time one drain feeds frames, s (None: count bound only); the same again for dropping
        self.drain_budget_s: float | None = None
        self._timer = timer
        self.losses = 0
        self.reopen_attempts = 0
        self.reopens = 0
        #: when several roles share this port: (id << 1 | extended) -> role of the frames that are not
        #: the port's own role (e.g. the LIN-over-CAN ids on the main bus); None = one role
        self.role_of: dict[int, str] | None = None
        self._consecutive_failures = 0
        self._backoff = params.reopen_backoff_s
        self._next_attempt = 0.0
        self._cap = params.drain_max_frames
        self._retries = params.send_retries
        self._lost_after = params.lost_after_failures

    # -- life cycle --------------------------------------------------------

    @property
    def up(self) -> bool:
        return self.bus is not None

    @property
    def errors(self) -> int:
        """Every bus problem so far (failed sends, receive errors, losses)."""
        return self.send_failures + self.recv_errors + self.recv_garbage + self.losses

    def _open_bus(self) -> can.BusABC:
        kwargs = self.params.open_kwargs(self.interface, self.channel, fd=self.name == "main" and self.params.fd)
        native = bool(self.filters) and filters_natively(self.interface)
        if native:
            kwargs["can_filters"] = self.filters
        bus = self.opener(**kwargs)
        self.kernel_filtered = native
        return bus

    def open(self) -> None:
        """First open: a failure here is a :class:`BusError` (nothing runs yet)."""
        try:
            self.bus = self._open_bus()
        except BUS_EXCEPTIONS as err:
            raise BusError(
                f"bus.{self.name}: expected to open python-can interface {self.interface!r} "
                f"channel {self.channel!r}, but got {type(err).__name__}: {err}"
            ) from err
        LOG.info(
            "%s bus open: %s %s (%s filters)",
            self.label, self.interface, self.channel, "kernel" if self.kernel_filtered else "codec",
        )

    def close(self) -> None:
        bus, self.bus = self.bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except BUS_EXCEPTIONS as err:
                LOG.warning("%s bus: shutdown failed: %s", self.label, err)

    def lose(self, now: float, err: BaseException | str) -> None:
        """Mark the interface lost: shut it down and schedule a reopen."""
        if self.bus is None:
            return
        self.losses += 1
        LOG.warning(
            "%s bus lost (%s); reopening in %.2f s (loss %d)", self.label, err, self._backoff, self.losses
        )
        self.close()
        self._consecutive_failures = 0
        self._next_attempt = now + self._backoff

    def poll(self, now: float) -> bool:
        """Between frames: reopen a lost interface when its backoff has passed. True if it is up."""
        if self.bus is not None:
            return True
        if now < self._next_attempt:
            return False
        self.reopen_attempts += 1
        try:
            self.bus = self._open_bus()
        except BUS_EXCEPTIONS as err:
            self._backoff = min(self._backoff * 2.0, self.params.reopen_backoff_max_s)
            self._next_attempt = now + self._backoff
            LOG.warning("%s bus: reopen failed (%s); next attempt in %.2f s", self.label, err, self._backoff)
            return False
        self.reopens += 1
        self._backoff = self.params.reopen_backoff_s
        LOG.warning("%s bus reopened: %s %s", self.label, self.interface, self.channel)
        return True

    # -- per frame ---------------------------------------------------------

    def drain(
        self,
        feed: Callable[[can.Message, float, str], object],
        now: float,
        role: str,
        record: Callable[[can.Message], object] | None,
    ) -> int:
        """Read at most ``drain_max_frames`` frames within ``drain_budget_s``; hand each to ``feed`` (and ``record``).

        Beyond either bound what is still queued is dropped and counted (see the module notes).
        """
        bus = self.bus
        if bus is None:
            return 0
        recv = bus.recv
        n = 0
        cap = self._cap
        role_of = self.role_of
        budget = self.drain_budget_s
        timer = self._timer
        t_end = timer() + budget if budget is not None else math.inf
        try:
            while n < cap:
                msg = recv(0.0)
                if msg is None:
                    self.received += n
                    return n
                n += 1
                if role_of is None:
                    feed(msg, now, role)
                else:
                    feed(msg, now, role_of.get((msg.arbitration_id << 1) | msg.is_extended_id, role))
                if record is not None:
                    record(msg)
                if not n & 15 and timer() > t_end:  # the clock read every 16 frames only
                    break
            self.received += n
            self._shed(recv, t_end + (budget if budget is not None else 0.0))
        except RECV_LOST_EXCEPTIONS as err:
            self.recv_errors += 1
            self.received += n
            self.lose(now, f"receive failed: {type(err).__name__}: {err}")
        except Exception as err:  # one malformed packet (a decode error of the interface): skip it
            self.recv_garbage += 1
            self.received += n
            if self.recv_garbage == 1 or not self.recv_garbage & 1023:
                LOG.warning("%s bus: bad frame skipped (%d so far): %s: %s",
                            self.label, self.recv_garbage, type(err).__name__, err)
        return n

    def _shed(self, recv: Callable[[float], can.Message | None], t_end: float) -> None:
        """Read and drop what is queued beyond the drain's bounds: at most ``4 * cap`` frames, until ``t_end``."""
        timer = self._timer
        dropped = 0
        limit = 4 * self._cap
        while dropped < limit:
            if recv(0.0) is None:
                break
            dropped += 1
            if not dropped & 15 and timer() > t_end:
                break
        self.rx_dropped += dropped

    def send(self, msg: can.Message, now: float) -> bool:
        """Send ``msg`` now; retry, then drop and count (see the module notes). Never raises."""
        bus = self.bus
        if bus is None:
            self.dropped += 1
            return False
        err: BaseException | None = None
        for _ in range(self._retries + 1):
            try:
                bus.send(msg, 0.0)
            except BUS_EXCEPTIONS as e:
                self.send_failures += 1
                err = e
                continue
            self.sent += 1
            self._consecutive_failures = 0
            return True
        self.dropped += 1
        self._consecutive_failures += 1
        if self._consecutive_failures >= self._lost_after:
            self.lose(now, f"{self._consecutive_failures} sends failed in a row, last: {err}")
        return False

    def bound_drain(self, budget_s: float | None, timer: Callable[[], float]) -> None:
        """Bound each drain to ``budget_s`` on ``timer`` (the daemon's clock) as well as to the frame count."""
        self.drain_budget_s = budget_s
        self._timer = timer

    def counters(self) -> dict[str, int]:
        return {
            "received": self.received,
            "sent": self.sent,
            "send_failures": self.send_failures,
            "dropped": self.dropped,
            "recv_errors": self.recv_errors,
            "recv_garbage": self.recv_garbage,
            "rx_dropped": self.rx_dropped,
            "losses": self.losses,
            "reopen_attempts": self.reopen_attempts,
            "reopens": self.reopens,
        }


def check_fd(params: BusParams, codec: Any, source: str | None = None) -> None:
    """At start: refuse a classic main bus when a message the codec sends or receives on it is CAN FD."""
    shared = params.lin_interface is None  # the LIN role's frames travel on the main bus too
    messages = [rx.message for rx in codec.command_messages if shared or rx.role == "main"]
    messages += [tx.message for tx in codec.sent_messages if shared or tx.role == "main"]
    require_fd(params, messages, source)


class BusSet:
    """The ports the codec's roles need, built from the ``bus:`` section."""

    def __init__(
        self,
        params: BusParams,
        roles: tuple[str, ...] | list[str],
        filters_of: Callable[[str], list[dict[str, Any]]],
        opener: Opener | None = None,
        owner: str = "",
    ) -> None:
        self.params = params
        # ``owner`` ("ECU emulator") names ports in the log that are not the simulator's own, so that one
        # interface failing on both sides reads as two buses, never as the simulator's bus lost twice
        prefix = f"{owner} " if owner else ""
        main = BusPort("main", params.interface, params.channel, params, opener=opener, label=f"{prefix}main")
        self.ports: list[BusPort] = [main]
        #: role -> port
        self.by_role: dict[str, BusPort] = {}
        main_filters: list[dict[str, Any]] = []
        for role in roles:
            if role == "lin" and params.lin_interface is not None and params.lin_channel is not None:
                lin = BusPort("lin", params.lin_interface, params.lin_channel, params, opener=opener,
                              label=f"{prefix}lin")
                lin.filters = list(filters_of(role)) or None
                self.ports.append(lin)
                self.by_role[role] = lin
            else:
                role_filters = list(filters_of(role))
                main_filters.extend(role_filters)
                self.by_role[role] = main
                if role != "main":  # frames of this role arrive on the main port: tell them apart by id
                    if main.role_of is None:
                        main.role_of = {}
                    for f in role_filters:
                        main.role_of[(int(f["can_id"]) << 1) | bool(f.get("extended", False))] = role
        if "main" not in self.by_role:
            self.by_role["main"] = main
        main.filters = main_filters or None
        #: (port, role handed to the codec for frames read from it)
        self.readers: list[tuple[BusPort, str]] = [(p, p.name) for p in self.ports]

    def open(self) -> None:
        opened: list[BusPort] = []
        try:
            for port in self.ports:
                port.open()
                opened.append(port)
        except BusError:
            for port in opened:
                port.close()
            raise

    def close(self) -> None:
        for port in self.ports:
            port.close()

    def poll(self, now: float) -> None:
        for port in self.ports:
            if port.bus is None:
                port.poll(now)

    @property
    def up(self) -> bool:
        return all(p.bus is not None for p in self.ports)

    @property
    def errors(self) -> int:
        return sum(p.errors for p in self.ports)
