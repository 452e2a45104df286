"""Faults on the frames a side sends: a message stopped, re-timed, its counter frozen, its CRC broken, a signal held.

:class:`TxFaults` applies a set of them to a :class:`~auxhil.bus.encoder.Scheduler`
at a frame boundary (the daemon's loop, the test harness, ``replay --out``)::

    faults = TxFaults(scheduler)
    faults.apply([("bus.hold", {"message": "SIM_Electrical", "signal": "AltCurrent", "value": 0.0})])
    faults.apply([])          # every message healthy again

The scheduler itself only calls a message's :class:`TxFault` when it has one
(``TxMessage.fault``): a healthy send path runs exactly as before.

**CRC corruption** goes through :data:`CORRUPTORS`: a protection layer (E2E)
registers a function for the messages it protects, which returns the payload
with a wrong CRC; without one, :func:`corrupt_generic` breaks the message's
checksum signal (a signal named ``*crc*`` or ``*checksum*``, inverted) or
else its counter (consecutive frames then repeat or jump), so a receiver
checking either sees the frames as bad.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from auxhil.bus.encoder import AliveCounter, CycleGrid
from auxhil.errors import ConfigError

if TYPE_CHECKING:
    from auxhil.bus.encoder import Scheduler, TxMessage

#: ``corrupt(tx, payload) -> payload or None``: tried in order; None passes to the next (then the generic one)
CORRUPTORS: list[Callable[[TxMessage, bytes], bytes | None]] = []


def corrupt_generic(tx: TxMessage, payload: bytes) -> bytes:
    """The payload with its checksum signal inverted, else its counter off by half its range, else the last byte."""
    message = tx.message
    names = [s.name for s in message.signals]
    target = next((n for n in names if "crc" in n.lower() or "checksum" in n.lower()), None)
    counter = tx.spec.alive or next((n for n in names if "counter" in n.lower() or "alive" in n.lower()), None)
    name = target or counter
    if name is None:
        return payload[:-1] + bytes([payload[-1] ^ 0xFF])
    signal = message.get_signal_by_name(name)
    raw = message.decode(payload, decode_choices=False, scaling=False)
    modulo = 1 << signal.length
    value = int(raw[name])
    if target:
        raw[name] = value ^ (modulo - 1)
    else:  # off by half the range plus its parity: consecutive frames repeat or jump by two, never count by one
        raw[name] = (value + max(1, modulo // 2) + (value & 1)) % modulo
    data: bytes = message.encode(raw, scaling=False, strict=False)
    return data


def corrupt(tx: TxMessage, payload: bytes) -> bytes:
    for fn in CORRUPTORS:
        out = fn(tx, payload)
        if out is not None:
            return out
    return corrupt_generic(tx, payload)


class _FrozenAlive(AliveCounter):
    """An alive counter that repeats its current value."""

    __slots__ = ()

    def next(self) -> int:
        return self.value


class TxFault:
    """What is wrong with one message's sends: held signals, a corrupted CRC."""

    def __init__(self) -> None:
        #: (position in the layout, physical value) of held signals
        self.held: list[tuple[int, float]] = []
        self.corrupt_crc = False

    def on_values(self, tx: TxMessage, values: list[float]) -> None:
        for pos, value in self.held:
            values[pos] = value

    def on_payload(self, tx: TxMessage, payload: bytes) -> bytes:
        return corrupt(tx, payload) if self.corrupt_crc else payload


class TxFaults:
    """The bus faults of one scheduler; :meth:`apply` sets the whole active set at a frame boundary."""

    def __init__(self, scheduler: Scheduler) -> None:
        self.scheduler = scheduler
        self._by_name = {tx.message.name: tx for tx in scheduler.messages}
        # the healthy send set-up, to go back to
        self._healthy = {name: (tx.grid.cycle_ns, tx.alive) for name, tx in self._by_name.items()}

    def message(self, name: Any, path: str = "args.message") -> TxMessage:
        tx = self._by_name.get(name) if isinstance(name, str) else None
        if tx is None:
            raise ConfigError([f"{path}: expected one of the sent messages {', '.join(self._by_name)}, "
                               f"but got {name!r}"])
        return tx

    def check(self, name: str, args: Mapping[str, Any]) -> None:
        """Refuse a fault whose message or signal this side does not send."""
        tx = self.message(args.get("message"))
        if name == "bus.hold" and args.get("signal") not in tx.layout.names:
            raise ConfigError([f"args.signal: expected a signal of {tx.message.name} "
                               f"({', '.join(tx.layout.names)}), but got {args.get('signal')!r}"])

    def apply(self, active: Sequence[tuple[str, Mapping[str, Any]]]) -> None:
        """Make exactly ``active`` (fault name, full args) take effect from the next send on."""
        for name, args in active:
            self.check(name, args)
        cycles = {tx_name: cycle_ns for tx_name, (cycle_ns, _) in self._healthy.items()}
        for name, args in active:
            if name == "bus.cycle":
                cycles[args["message"]] = max(1, round(float(args["cycle_s"]) * 1e9))
        for tx_name, tx in self._by_name.items():
            tx.active = True
            tx.fault = None
            tx.alive = self._healthy[tx_name][1]
            if tx.grid.cycle_ns != cycles[tx_name]:  # a grid already at its period keeps its place
                tx.grid = _regrid(tx.grid, cycles[tx_name])
        for name, args in active:
            self._apply_one(name, args, self.message(args["message"]))
        self.scheduler.rescan()

    def _apply_one(self, name: str, args: Mapping[str, Any], tx: TxMessage) -> None:
        if name == "bus.stop":
            tx.active = False
        elif name == "bus.cycle":
            pass  # the grid is set in apply
        elif name == "bus.freeze_counter":
            if tx.alive is not None:
                frozen = _FrozenAlive.__new__(_FrozenAlive)
                frozen.name, frozen.modulo, frozen.value = tx.alive.name, tx.alive.modulo, tx.alive.value
                tx.alive = frozen
        elif name == "bus.corrupt_crc":
            _fault_of(tx).corrupt_crc = True
        elif name == "bus.hold":
            _fault_of(tx).held.append((tx.layout.names.index(args["signal"]), float(args["value"])))
        else:
            raise ConfigError([f"fault: expected a bus fault, but got {name!r}"])


def _fault_of(tx: TxMessage) -> TxFault:
    if tx.fault is None:
        tx.fault = TxFault()
    return tx.fault


def _regrid(grid: CycleGrid, cycle_ns: int) -> CycleGrid:
    """A grid of period ``cycle_ns`` whose first send is at its first point at or after the old grid's next one:
    a new period starts without an extra frame in between (the phase stays)."""
    new = CycleGrid(cycle_ns / 1e9, grid.phase_ticks)
    new.next_index = -(-(grid.next_index * grid.cycle_ns) // new.cycle_ns)
    return new
