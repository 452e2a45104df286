"""DBC codec: frames in -> plant inputs, plant outputs -> frames out.

:meth:`Codec.from_config` loads the databases the ``mapping:`` section names
and resolves every name in it against them and against the plant's inputs
and outputs; every missing or mistyped name is listed in ONE
:class:`~auxhil.errors.ConfigError`.  After that nothing is looked up by name
in the hot path: each received message has its precomputed list of input
slots, each sent message its precomputed list of output slots.

Receive path (:meth:`Codec.feed`) never raises.  What it does with each kind
of frame, each counted in :class:`CodecCounters`:

* error frame: counted, ignored;
* an id no mapped message has on that bus role: counted (``unknown_id``), ignored;
* remote frame for a mapped id: counted, ignored;
* CAN FD frame for a classic message: counted (``fd_on_classic``), ignored;
* wrong data length: counted (``wrong_length``), ignored;
* a frame whose alive counter did not change since the previous one: counted
  (``stale_alive``), its values ignored and it does not refresh the timeout
  (a frozen counter therefore times out like a silent sender);
* a decoded value outside the DBC range or the input's physical range:
  clamped to the nearer limit, counted (``clamped``) and flagged in the
  diagnostics message;
* anything else that goes wrong while decoding: counted (``decode_errors``).

Send path (:meth:`Codec.frames_due`): each simulator message is sent on the
first frame at or after each multiple of its ``GenMsgCycleTime``, computed in
integer nanoseconds from the tick number (no drift).  A non-finite output is
replaced by the last value sent for that signal (0 clamped into range before
any) and counted; values are clamped to what the signal can carry.
:func:`encode_checked` refuses a non-finite value with a
:class:`~auxhil.errors.CodecError` as the last line of defence.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from math import isfinite
from operator import attrgetter
from pathlib import Path
from typing import TYPE_CHECKING, Any

import can
import cantools
from cantools.database.conversion import IdentityConversion, LinearConversion

from auxhil.bus.mapping import ROLES, MappingParams
from auxhil.errors import CodecError, ConfigError
from auxhil.signals import INPUTS, OUTPUTS

if TYPE_CHECKING:
    from auxhil.config import Config

LOG = logging.getLogger(__name__)

#: input whose message's age becomes ``alternator_lin_age_s``
LIN_SETPOINT_INPUT = "alternator_setpoint_v"
LIN_AGE_INPUT = "alternator_lin_age_s"

#: DiagFlags bits
DIAG_INPUT_CLAMPED = 1
DIAG_OUTPUT_REPLACED = 2
DIAG_MALFORMED = 4
DIAG_UNKNOWN_ID = 8

_LOG_EVERY_S = 10.0


@dataclass
class CodecCounters:
    """What the codec saw and did, by kind (issue 7)."""

    #: frames handed to :meth:`Codec.feed`
    frames: int = 0
    #: frames decoded into inputs
    accepted: int = 0
    #: ids no mapped message has on that bus role
    unknown_id: int = 0
    #: wrong data length for the id
    wrong_length: int = 0
    #: remote frames
    remote: int = 0
    #: error frames
    error_frames: int = 0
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
    #: messages encoded by :meth:`Codec.frames_due`
    sent: int = 0
    #: input name -> times it was clamped
    clamped_by_input: dict[str, int] = field(default_factory=dict)

    @property
    def malformed(self) -> int:
        """Wrong-length plus undecodable frames."""
        return self.wrong_length + self.decode_errors


@dataclass
class SimStatus:
    """What the runtime reports in ``SIM_Status`` (filled by the loop)."""

    #: frames that overran since start
    overruns: int = 0
    #: worst frame compute time since the previous status message, us
    worst_compute_us: float = 0.0
    #: device fault bits (bit i = device i in belt order)
    fault_flags: int = 0
    #: failed sends and bus errors since start
    bus_errors: int = 0


# -- helpers ---------------------------------------------------------------


def _frame_key(arbitration_id: int, extended: bool) -> int:
    return (arbitration_id << 1) | (1 if extended else 0)


def signal_limits(signal: Any) -> tuple[float, float]:
    """The physical range a cantools signal can carry: its DBC range within its raw range."""
    lo = -math.inf
    hi = math.inf
    if not signal.is_float:
        length = signal.length
        if signal.is_signed:
            raw_lo, raw_hi = -(1 << (length - 1)), (1 << (length - 1)) - 1
        else:
            raw_lo, raw_hi = 0, (1 << length) - 1
        scale = float(signal.scale)
        offset = float(signal.offset)
        a = raw_lo * scale + offset
        b = raw_hi * scale + offset
        lo, hi = min(a, b), max(a, b)
    if signal.minimum is not None:
        lo = max(lo, float(signal.minimum))
    if signal.maximum is not None:
        hi = min(hi, float(signal.maximum))
    if lo > hi:  # an inconsistent database: trust the raw range
        lo, hi = min(lo, hi), max(lo, hi)
    return lo, hi


def _static_value(signal: Any) -> float:
    """The value sent in a signal nobody maps: its initial value, else 0 clamped into range."""
    lo, hi = signal_limits(signal)
    initial = getattr(signal, "initial", None)
    if isinstance(initial, (int, float)) and not isinstance(initial, bool) and math.isfinite(initial):
        value = float(initial)
    else:
        value = 0.0
    return min(max(value, lo), hi)


def encode_checked(message: Any, values: Mapping[str, float]) -> bytes:
    """``message.encode(values)`` refusing NaN and infinity (:class:`CodecError`)."""
    for name, value in values.items():
        if not math.isfinite(value):
            raise CodecError(f"{message.name}.{name}: expected a finite value, but got {value!r}")
    try:
        data: bytes = message.encode(dict(values), scaling=True, padding=False, strict=False)
    except Exception as err:  # cantools raises several kinds here
        raise CodecError(f"{message.name}: cannot encode {dict(values)!r}: {err}") from err
    return data


class Frame(can.Message):
    """A frame auxhil sends: a :class:`can.Message` that deep-copies cheaply.

    python-can's ``virtual`` bus deep-copies each frame once per receiver;
    :meth:`can.Message.__deepcopy__` deep-copies its channel and data through
    the generic ``copy.deepcopy`` machinery (6.2 us per frame).  This copy
    builds the same plain :class:`can.Message` directly (1.5 us); everything
    else is python-can's.
    """

    __slots__ = ()

    def __deepcopy__(self, memo: dict[int, Any] | None) -> can.Message:
        return can.Message(
            timestamp=self.timestamp,
            arbitration_id=self.arbitration_id,
            is_extended_id=self.is_extended_id,
            is_remote_frame=self.is_remote_frame,
            is_error_frame=self.is_error_frame,
            channel=self.channel,  # None, a str or an int on every interface auxhil opens: immutable
            dlc=self.dlc,
            data=bytearray(self.data),
            is_fd=self.is_fd,
            is_rx=self.is_rx,
            bitrate_switch=self.bitrate_switch,
            error_state_indicator=self.error_state_indicator,
            check=False,
        )


def make_frame(message: Any, data: bytes, timestamp: float, channel: Any = None) -> can.Message:
    """A python-can frame for a cantools message (a :class:`Frame`)."""
    return Frame(
        timestamp=timestamp,
        arbitration_id=message.frame_id,
        is_extended_id=bool(message.is_extended_frame),
        is_fd=bool(message.is_fd),
        data=data,
        channel=channel,
        check=False,
    )


#: cantools conversions whose ``numeric_scaled_to_raw`` is ``round((v - offset) / scale)``
_INLINE_CONVERSIONS = (LinearConversion, IdentityConversion)


class FrameLayout:
    """Bit positions of some signals of a cantools message, to pack and unpack them fast.

    Derived at start-up from the database (start bit, length, byte order,
    sign, scale, offset: the DBC stays the only source of the layout); it does
    what cantools' ``decode``/``encode`` do for plain integer signals, minus
    their per-call overhead.  Messages with float signals, multiplexers or
    containers use cantools itself (:attr:`fast` is False).
    """

    __slots__ = ("fast", "fields", "length", "message", "names", "signals")

    def __init__(self, message: Any, names: Sequence[str]) -> None:
        self.message = message
        self.length = int(message.length)
        self.names: tuple[str, ...] = tuple(names)
        self.signals = [message.get_signal_by_name(n) for n in self.names]
        self.fast = not (
            message.is_container
            or any(s.is_multiplexer or s.multiplexer_ids for s in message.signals)
            or any(s.is_float for s in self.signals)
        )
        total = 8 * self.length
        fields = []
        for sig in self.signals:
            length = int(sig.length)
            if sig.byte_order == "little_endian":
                big, shift = False, int(sig.start)
            else:
                msb = 8 * (sig.start // 8) + (7 - (sig.start % 8))  # cantools' network bit number
                big, shift = True, total - (msb + length)
            if shift < 0 or (not big and shift + length > total):
                self.fast = False
            conv = sig.conversion
            # plain linear scalings are inlined in pack (cantools' own formula); others call cantools
            inline = type(conv) in _INLINE_CONVERSIONS and not conv.is_float
            fields.append(
                (big, shift, (1 << length) - 1, (1 << (length - 1)) if sig.is_signed else 0, 1 << length,
                 float(sig.scale), float(sig.offset), None if inline else conv.numeric_scaled_to_raw)
            )
        self.fields = fields

    def unpack(self, data: bytes | bytearray) -> list[float]:
        """The physical values of :attr:`names` in ``data`` (``len(data)`` must be the message's)."""
        if not self.fast:
            decoded = self.message.decode(data, False, True)
            return [float(decoded[n]) for n in self.names]
        lit = int.from_bytes(data, "little")
        big_int = int.from_bytes(data, "big")
        out = []
        for big, shift, mask, sign, span, scale, offset, _ in self.fields:
            raw = ((big_int if big else lit) >> shift) & mask
            if raw & sign:
                raw -= span
            out.append(raw * scale + offset)
        return out

    def pack(self, values: Sequence[float]) -> bytes:
        """A frame with :attr:`names` (every signal of the message) set to ``values``.

        A non-finite value raises :class:`ValueError` (never a frame with NaN in it).
        """
        if not self.fast:
            for v in values:
                if not isfinite(v):
                    raise ValueError(f"expected finite values, but got {v!r}")
            data: bytes = self.message.encode(dict(zip(self.names, values)), scaling=True, padding=False, strict=False)
            return data
        lit = 0
        big_int = 0
        for (big, shift, mask, _, _, scale, offset, to_raw), v in zip(self.fields, values):
            if not isfinite(v):
                raise ValueError(f"expected finite values, but got {v!r}")
            raw = (round((v - offset) / scale) if to_raw is None else to_raw(v)) & mask
            if big:
                big_int |= raw << shift
            else:
                lit |= raw << shift
        n = self.length
        return (big_int | int.from_bytes(lit.to_bytes(n, "little"), "big")).to_bytes(n, "big")


class CycleGrid:
    """When a cyclic message is due: at the first tick at or after each multiple of its cycle.

    Integer nanoseconds throughout, so an hour of ticks does not drift.  A
    skipped tick (overrun) sends once on the next one, never a burst.  The
    grid may start ``phase_ticks`` frames late, so that messages of one
    sender do not all fall on the same frame (the burst would set the
    worst-case frame time; :func:`stagger` picks the phases); the cycle
    stays exact.
    """

    __slots__ = ("cycle_ns", "next_index", "phase_ticks")

    def __init__(self, cycle_s: float, phase_ticks: int = 0) -> None:
        self.cycle_ns = max(1, round(cycle_s * 1e9))
        self.phase_ticks = phase_ticks
        self.next_index = 0

    def due(self, tick: int, frame_ns: int) -> bool:
        t_ns = (tick - self.phase_ticks) * frame_ns
        if t_ns >= self.next_index * self.cycle_ns:
            self.next_index = t_ns // self.cycle_ns + 1
            return True
        return False

    def reset(self) -> None:
        self.next_index = 0

    def next_tick(self, frame_ns: int) -> int:
        """The first tick at which :meth:`due` can be true again."""
        return self.phase_ticks + -(-(self.next_index * self.cycle_ns) // frame_ns)


def frame_ns_of(frame_s: float) -> int:
    return max(1, round(frame_s * 1e9))


#: the window over which :func:`stagger` balances the sends, s (a whole number of every usual cycle)
STAGGER_WINDOW_S = 1.0


def _window(frame_s: float) -> int:
    """Frames in :data:`STAGGER_WINDOW_S`."""
    return max(1, round(STAGGER_WINDOW_S / frame_s))


def _window_ticks(cycle_ns: int, frame_ns: int, n: int) -> list[int]:
    """The ticks of a window of ``n`` frames on which a grid of ``cycle_ns`` starting at tick 0 is due."""
    grid = CycleGrid(cycle_ns / 1e9, 0)
    return [t for t in range(n) if grid.due(t, frame_ns)]


def stagger(cycles_s: Sequence[float], frame_s: float, busy: Sequence[int] | None = None) -> list[int]:
    """Start ticks (phases) for cyclic messages so that as few as possible share a frame.

    Greedy, in the given order: each message takes the phase within its
    cycle that keeps the most loaded frame of :data:`STAGGER_WINDOW_S` least
    loaded (then the sum of squared loads; then the earliest phase).
    ``busy`` is a load already on the frames (e.g. another sender's
    messages), one count per tick of the window.  A frame that sends two
    messages costs two encodes and two sends: spreading them keeps the worst
    frame (the p99) down, the cycle times stay exact.
    """
    frame_ns = frame_ns_of(frame_s)
    n = _window(frame_s)
    load = list(busy) if busy is not None else [0] * n
    if len(load) != n:
        raise ValueError(f"busy: expected {n} frame loads, but got {len(load)}")
    phases: list[int] = []
    for cycle_s in cycles_s:
        cycle_ns = CycleGrid(cycle_s).cycle_ns
        base = _window_ticks(cycle_ns, frame_ns, n)
        span = max(1, -(-cycle_ns // frame_ns))  # phases 0 .. one cycle of frames
        best: tuple[int, int, int] | None = None
        for phase in range(span):
            ticks = [(t + phase) % n for t in base]  # the window repeats: a late start wraps around
            worst = max((load[t] for t in ticks), default=0)
            squares = sum(2 * load[t] + 1 for t in ticks)  # the growth of sum(load^2)
            if best is None or (worst, squares) < best[:2]:
                best = (worst, squares, phase)
        phase = best[2] if best is not None else 0
        for t in base:
            load[(t + phase) % n] += 1
        phases.append(phase)
    return phases


def frame_loads(grids: Sequence[CycleGrid], frame_s: float) -> list[int]:
    """How many of ``grids`` are due on each frame of the steady, repeating :data:`STAGGER_WINDOW_S`.

    The window wraps around (as in :func:`stagger`): a grid that starts late
    counts its sends of one whole window.  The grids themselves are not changed.
    """
    frame_ns = frame_ns_of(frame_s)
    n = _window(frame_s)
    load = [0] * n
    for g in grids:
        for t in _window_ticks(g.cycle_ns, frame_ns, n):
            load[(t + g.phase_ticks) % n] += 1
    return load


class AliveCounter:
    """A rolling counter signal: 0, 1, ..., its maximum, 0, ..."""

    __slots__ = ("modulo", "name", "value")

    def __init__(self, name: str, signal: Any) -> None:
        self.name = name
        _, hi = signal_limits(signal)
        self.modulo = max(1, int(hi) + 1)
        self.value = 0

    def next(self) -> int:
        v = self.value
        self.value = (v + 1) % self.modulo
        return v


# -- resolved structures -----------------------------------------------------


class _InputSlot:
    __slots__ = (
        "bit",
        "factor",
        "fallback",
        "has_value",
        "hi",
        "hold",
        "index",
        "lo",
        "name",
        "rx",
        "signal",
        "timed_out",
        "timeout_s",
        "value",
    )

    def __init__(self, name: str, signal: str, factor: float, lo: float, hi: float) -> None:
        self.name = name
        self.signal = signal
        self.factor = factor
        self.lo = lo
        self.hi = hi
        self.index = 0
        self.bit = 0
        self.timeout_s = math.inf
        self.fallback = 0.0
        self.hold = False
        self.value = 0.0
        self.has_value = False
        self.timed_out = True
        self.rx: _RxMessage | None = None


class _RxMessage:
    __slots__ = ("alive", "fresh_s", "is_fd", "last_alive", "layout", "length", "message", "role", "slots")

    def __init__(self, message: Any, role: str, alive: str | None) -> None:
        self.message = message
        self.role = role
        self.alive = alive
        self.length = int(message.length)
        self.is_fd = bool(message.is_fd)
        self.slots: list[_InputSlot] = []
        self.last_alive: float | None = None
        self.fresh_s: float | None = None
        self.layout: FrameLayout | None = None

    def compile(self) -> None:
        """Fix the layout: the alive counter (if any) first, then the slots' signals."""
        names = ([self.alive] if self.alive else []) + [s.signal for s in self.slots]
        self.layout = FrameLayout(self.message, names)


class _TxSlot:
    __slots__ = ("factor", "hi", "last", "lo", "output", "pos", "signal")

    def __init__(self, signal: str, output: str, factor: float, lo: float, hi: float, pos: int) -> None:
        self.signal = signal
        self.output = output
        self.factor = factor
        self.lo = lo
        self.hi = hi
        self.pos = pos
        #: last value sent, the replacement for a non-finite one
        self.last = min(max(0.0, lo), hi)


class TxMessage:
    """One cyclic message a side sends: static values, slots, alive counter, cycle grid."""

    __slots__ = (
        "alive", "alive_pos", "base", "grid", "kind", "layout", "message", "next_tick", "role", "slots", "static",
    )

    def __init__(self, message: Any, role: str, alive: str | None, kind: str, phase_ticks: int = 0) -> None:
        self.message = message
        self.role = role
        self.kind = kind
        self.grid = CycleGrid((message.cycle_time or 0) / 1000.0, phase_ticks)
        #: the grid is not due before this tick (kept by :meth:`Codec.frames_due`)
        self.next_tick = 0
        names = [sig.name for sig in message.signals]
        self.layout = FrameLayout(message, names)
        self.alive = AliveCounter(alive, message.get_signal_by_name(alive)) if alive else None
        self.alive_pos = names.index(alive) if alive else -1
        self.static: dict[str, float] = {sig.name: _static_value(sig) for sig in message.signals}
        #: every signal's value in layout order before the slots are filled
        self.base: list[float] = [self.static[n] for n in names]
        self.slots: list[_TxSlot] = []

    def add(self, signal: str, output: str, factor: float = 1.0) -> None:
        sig = self.message.get_signal_by_name(signal)
        lo, hi = signal_limits(sig)
        self.slots.append(_TxSlot(signal, output, factor, lo, hi, self.layout.names.index(signal)))

    def encode(self, values: list[float]) -> bytes:
        """``values`` (layout order, alive counter filled in here) as frame data; non-finite -> CodecError."""
        if self.alive is not None:
            values[self.alive_pos] = self.alive.next()
        try:
            return self.layout.pack(values)
        except (ValueError, OverflowError, TypeError) as err:
            shown = dict(zip(self.layout.names, values))
            raise CodecError(f"{self.message.name}: cannot encode {shown!r}: {err}") from err


@dataclass(frozen=True)
class MeasuredSignal:
    """A resolved measured signal (``mapping.measured``)."""

    #: plant output it measures
    output: str
    #: bus role
    role: str
    #: cantools message
    message: Any
    #: signal name
    signal: str
    #: plant value = factor x decoded value
    factor: float


# -- resolution ----------------------------------------------------------------


class _Databases:
    """Every message of the mapping's databases by name (first one wins)."""

    def __init__(self, params: MappingParams, base_dir: Path, problems: list[str]) -> None:
        self.by_name: dict[str, Any] = {}
        self.where: dict[str, str] = {}
        self.paths: list[Path] = []
        for i, rel in enumerate(params.databases):
            path = Path(rel)
            if not path.is_absolute():
                path = base_dir / path
            self.paths.append(path)
            key = f"mapping.databases[{i}]"
            if not path.is_file():
                problems.append(f"{key}: expected a database file, but got {str(path)!r}, which does not exist")
                continue
            try:
                db = _load_database(path)
            except Exception as err:  # cantools raises many kinds on a bad file
                problems.append(f"{key}: expected a database file cantools reads, but got {str(path)!r}: {err}")
                continue
            messages = getattr(db, "messages", None)
            if messages is None:
                problems.append(f"{key}: expected a CAN database, but got {str(path)!r}, a diagnostics database")
                continue
            for msg in messages:
                if msg.name not in self.by_name:
                    self.by_name[msg.name] = msg
                    self.where[msg.name] = str(path)

    def message(self, name: str, key: str, problems: list[str]) -> Any | None:
        msg = self.by_name.get(name)
        if msg is None:
            near = _near(name, self.by_name)
            problems.append(f"{key}: expected a message in the databases{near}, but got {name!r}")
        return msg

    @staticmethod
    def signal(message: Any, name: str | None, key: str, problems: list[str]) -> bool:
        if name is None:
            return False
        names = [s.name for s in message.signals]
        if name not in names:
            near = _near(name, names)
            problems.append(f"{key}: expected a signal of {message.name}{near}, but got {name!r}")
            return False
        return True


_DB_CACHE: dict[tuple[str, int, int], Any] = {}


def _load_database(path: Path) -> Any:
    """``cantools.database.load_file``, cached while the file's size and mtime stay the same."""
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    db = _DB_CACHE.get(key)
    if db is None:
        db = cantools.database.load_file(str(path))
        if len(_DB_CACHE) > 16:
            _DB_CACHE.clear()
        _DB_CACHE[key] = db
    return db


def _near(name: str, candidates: Iterable[str]) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.6)
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""


class Codec:
    """The resolved mapping: decode, timeouts, encode, schedules.  See the module doc."""

    def __init__(
        self,
        params: MappingParams,
        base_dir: Path,
        input_defaults: Mapping[str, float],
        output_names: Sequence[str],
        source: str | None = None,
    ) -> None:
        problems: list[str] = []
        dbs = _Databases(params, base_dir, problems)
        self.params = params
        self.database_paths: tuple[Path, ...] = tuple(dbs.paths)
        self.counters = CodecCounters()
        self._diag_flags = 0
        self._t0: float | None = None
        self._frame_ns = 0
        self._frame_s = -1.0
        #: no simulator message is due before this tick (one compare on most ticks)
        self._next_due_tick = 0
        self._next_log = 0.0
        self._next_summary = _LOG_EVERY_S
        self._dirty = True
        self._cache: dict[str, float] = {}
        self._valid_from = math.inf
        self._valid_until = -math.inf
        self._last_seen: tuple[int, ...] = (0,) * 9
        outputs = set(output_names)
        self.output_names: tuple[str, ...] = tuple(output_names)

        # message name -> role it is used on, to catch one message on two roles or both directions
        used: dict[str, tuple[str, str, str]] = {}

        def claim(name: str, role: str, direction: str, key: str) -> bool:
            prev = used.get(name)
            if prev is None:
                used[name] = (role, direction, key)
                return True
            if prev[0] != role or prev[1] != direction:
                problems.append(
                    f"{key}: expected {name} on one bus role in one direction, but {prev[2]} uses it "
                    f"as {prev[1]} on {prev[0]!r} and this as {direction} on {role!r}"
                )
                return False
            return True

        # inputs, in signals.INPUTS order
        self._rx: dict[str, dict[int, _RxMessage]] = {role: {} for role in ROLES}
        rx_by_name: dict[str, _RxMessage] = {}
        slots: list[_InputSlot] = []
        for name in INPUTS:
            imap = params.inputs.get(name)
            if imap is None:
                continue
            key = f"mapping.inputs.{name}"
            msg = dbs.message(imap.message, f"{key}.message", problems)
            if msg is None:
                continue
            ok = dbs.signal(msg, imap.signal, f"{key}.signal", problems)
            if imap.alive is not None:
                ok = dbs.signal(msg, imap.alive, f"{key}.alive", problems) and ok
            if not claim(msg.name, imap.bus, "an input", key):
                ok = False
            timeout = imap.timeout_s
            if timeout is None:
                if not msg.cycle_time:
                    problems.append(
                        f"{key}.timeout_s: expected a number since {msg.name} has no GenMsgCycleTime, but got null"
                    )
                    ok = False
                else:
                    timeout = params.timeout_cycles * msg.cycle_time / 1000.0
            if not ok:
                continue
            rx = rx_by_name.get(msg.name)
            if rx is None:
                rx = _RxMessage(msg, imap.bus, imap.alive)
                rx_by_name[msg.name] = rx
                self._rx[imap.bus][_frame_key(msg.frame_id, msg.is_extended_frame)] = rx
            elif rx.alive != imap.alive:
                problems.append(
                    f"{key}.alive: expected the same alive signal as the other inputs of {msg.name} "
                    f"({rx.alive!r}), but got {imap.alive!r}"
                )
                continue
            sig = msg.get_signal_by_name(imap.signal)
            lo, hi = signal_limits(sig)
            lo, hi = sorted((lo * imap.factor, hi * imap.factor))
            phys = INPUTS[name]
            slot = _InputSlot(name, imap.signal, imap.factor, max(lo, phys.minimum), min(hi, phys.maximum))
            if slot.lo > slot.hi:
                problems.append(
                    f"{key}.signal: expected a signal whose range overlaps the physical range "
                    f"[{phys.minimum}, {phys.maximum}] {phys.unit}, but {msg.name}.{imap.signal} x {imap.factor} "
                    f"carries [{lo}, {hi}]"
                )
                continue
            slot.timeout_s = float(timeout)  # type: ignore[arg-type]
            hold = imap.fallback == "hold"
            fallback = input_defaults[name] if imap.fallback is None or hold else imap.fallback
            slot.fallback = float(fallback)  # with ``hold``: the value until the first frame arrives
            slot.value = slot.fallback
            slot.hold = imap.bus == "lin" or hold
            slot.rx = rx
            rx.slots.append(slot)
            slots.append(slot)
        for i, slot in enumerate(slots):
            slot.index = i
            slot.bit = 1 << i
        self._slots = slots
        self.input_names: tuple[str, ...] = tuple(s.name for s in slots)
        self._lin_rx: _RxMessage | None = next((s.rx for s in slots if s.name == LIN_SETPOINT_INPUT), None)
        for rx in rx_by_name.values():
            rx.compile()
        self.command_messages: tuple[_RxMessage, ...] = tuple(rx_by_name.values())

        # outputs
        self._tx: list[TxMessage] = []
        #: canonical outputs the mapping names but the plant lacks (their signals send static values)
        self.absent_outputs: list[str] = []
        for mname, omap in params.outputs.items():
            key = f"mapping.outputs.{mname}"
            msg = dbs.message(mname, key, problems)
            if msg is None:
                continue
            ok = claim(msg.name, omap.bus, "an output", key)
            if not msg.cycle_time:
                problems.append(f"{key}: expected a message with a GenMsgCycleTime, but {mname} has none")
                ok = False
            if omap.alive is not None and not dbs.signal(msg, omap.alive, f"{key}.alive", problems):
                ok = False
            for sname, oname in omap.signals.items():
                if not dbs.signal(msg, sname, f"{key}.signals.{sname}", problems):
                    ok = False
                if oname not in outputs and oname not in OUTPUTS:
                    near = _near(oname, outputs)
                    problems.append(f"{key}.signals.{sname}: expected a plant output name{near}, but got {oname!r}")
                    ok = False
            if not ok:
                continue
            tx = TxMessage(msg, omap.bus, omap.alive, "outputs")
            for sname, oname in omap.signals.items():
                if oname in outputs:
                    tx.add(sname, oname, omap.factors.get(sname, 1.0))
                else:  # a canonical output of a device this plant does not have: its static value
                    self.absent_outputs.append(oname)
            self._tx.append(tx)

        # status and diagnostics
        self._status_fields: dict[str, str] = {}
        self._diag_fields: dict[str, str] = {}
        for kind, smap, fields_out in (
            ("status", params.status, self._status_fields),
            ("diagnostics", params.diagnostics, self._diag_fields),
        ):
            if smap is None:
                continue
            key = f"mapping.{kind}"
            msg = dbs.message(smap.message, f"{key}.message", problems)
            if msg is None:
                continue
            ok = claim(msg.name, smap.bus, "an output", key)
            if not msg.cycle_time:
                problems.append(f"{key}.message: expected a message with a GenMsgCycleTime, but {msg.name} has none")
                ok = False
            for fname, sname in vars(smap).items():
                if fname in ("message", "bus") or sname is None:
                    continue
                if not dbs.signal(msg, sname, f"{key}.{fname}", problems):
                    ok = False
                elif fname != "alive":
                    fields_out[fname] = sname
            if ok:
                tx = TxMessage(msg, smap.bus, smap.alive, kind)
                for fname, sname in fields_out.items():
                    tx.add(sname, fname)
                self._tx.append(tx)

        # measured
        measured: list[MeasuredSignal] = []
        for oname, mmap in params.measured.items():
            key = f"mapping.measured.{oname}"
            if oname not in outputs and oname not in OUTPUTS:
                problems.append(f"{key}: expected a plant output name{_near(oname, outputs)}, but got {oname!r}")
            msg = dbs.message(mmap.message, f"{key}.message", problems)
            if msg is None:
                continue
            if dbs.signal(msg, mmap.signal, f"{key}.signal", problems) and oname in outputs:
                measured.append(MeasuredSignal(oname, mmap.bus, msg, mmap.signal, mmap.factor))
        self.measured: tuple[MeasuredSignal, ...] = tuple(measured)
        self.databases = dbs.by_name

        if problems:
            raise ConfigError(problems, source)

        roles = {rx.role for rx in rx_by_name.values()} | {tx.role for tx in self._tx}
        self.roles: tuple[str, ...] = tuple(r for r in ROLES if r in roles)
        self._tx_by_role: dict[str, list[TxMessage]] = {r: [t for t in self._tx if t.role == r] for r in ROLES}
        #: the messages that carry plant outputs (what :meth:`rehearse` encodes)
        self._tx_outputs = [t for t in self._tx if t.kind == "outputs"]
        #: bit i set = i-th mapped input timed out (:attr:`input_names` order)
        self.timeout_flags: int = sum(s.bit for s in slots)
        #: names of the inputs timed out at the last :meth:`inputs` call
        self.timed_out: frozenset[str] = frozenset(s.name for s in slots)
        if self.absent_outputs:
            LOG.info("outputs the plant does not have, sent as static values: %s", ", ".join(self.absent_outputs))

    # -- construction ------------------------------------------------------

    @classmethod
    def from_config(cls, config: Config, output_names: Sequence[str]) -> Codec:
        """Resolve ``config``'s ``mapping:`` section against its databases and ``output_names``."""
        params = config.sections.get("mapping")
        if not isinstance(params, MappingParams):
            raise ConfigError(["mapping: expected a mapping section, but it is missing"], config.source)
        codec = cls(params, base_dir_of(config.source), config.inputs.as_dict(), output_names, config.source)
        codec.stagger(config.runtime.frame_s)
        return codec

    def stagger(self, frame_s: float) -> None:
        """Spread the simulator's cyclic messages over the frames of ``frame_s`` (:func:`stagger`)."""
        phases = stagger([t.grid.cycle_ns / 1e9 for t in self._tx], frame_s)
        for tx, phase in zip(self._tx, phases):
            tx.grid.phase_ticks = phase
        self.reset_schedule()

    # -- introspection -----------------------------------------------------

    @property
    def sent_messages(self) -> tuple[TxMessage, ...]:
        """Every message the simulator sends (outputs, status, diagnostics)."""
        return tuple(self._tx)

    def receive_filters(self, role: str) -> list[dict[str, Any]]:
        """python-can ``can_filters`` for the ids subscribed on ``role`` (so the kernel drops the rest)."""
        out = []
        for rx in self._rx.get(role, {}).values():
            ext = bool(rx.message.is_extended_frame)
            out.append({"can_id": rx.message.frame_id, "can_mask": 0x1FFFFFFF if ext else 0x7FF, "extended": ext})
        return out

    def timeout_bit(self, name: str) -> int:
        """The bit of input ``name`` in :attr:`timeout_flags`."""
        for s in self._slots:
            if s.name == name:
                return s.bit
        raise KeyError(name)

    def message(self, name: str) -> Any:
        """A cantools message of the mapping's databases by name."""
        return self.databases[name]

    # -- receive -----------------------------------------------------------

    def feed(self, msg: can.Message, now_s: float, role: str = "main") -> None:
        """Decode one received frame at time ``now_s``; never raises (see the module doc)."""
        c = self.counters
        c.frames += 1
        try:
            if self._t0 is None:
                self._t0 = now_s
            if msg.is_error_frame:
                c.error_frames += 1
                return
            table = self._rx.get(role)
            rx = table.get((msg.arbitration_id << 1) | (1 if msg.is_extended_id else 0)) if table else None
            if rx is None:
                c.unknown_id += 1
                self._diag_flags |= DIAG_UNKNOWN_ID
                return
            if msg.is_remote_frame:
                c.remote += 1
                return
            if msg.is_fd and not rx.is_fd:
                c.fd_on_classic += 1
                return
            data = msg.data
            if data is None or len(data) != rx.length:
                c.wrong_length += 1
                self._diag_flags |= DIAG_MALFORMED
                return
            values = rx.layout.unpack(data)  # type: ignore[union-attr]
            i = 0
            if rx.alive is not None:
                counter = values[0]
                if counter == rx.last_alive:
                    c.stale_alive += 1
                    return
                rx.last_alive = counter
                i = 1
            for slot in rx.slots:
                v = values[i] * slot.factor
                i += 1
                if not isfinite(v):
                    c.decode_errors += 1
                    self._diag_flags |= DIAG_MALFORMED
                    continue
                if v < slot.lo:
                    v = slot.lo
                    self._clamped(slot)
                elif v > slot.hi:
                    v = slot.hi
                    self._clamped(slot)
                slot.value = v
                slot.has_value = True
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
            self._diag_flags |= DIAG_MALFORMED
            if now_s >= self._next_log:
                self._next_log = now_s + _LOG_EVERY_S
                LOG.warning("undecodable frame %r (%d so far)", msg, c.decode_errors, exc_info=True)

    def _log_counters(self, now_s: float) -> None:
        """At most every ``_LOG_EVERY_S``: a warning when frames were refused or values clamped since the last."""
        self._next_summary = now_s + _LOG_EVERY_S
        c = self.counters
        seen = (c.unknown_id, c.wrong_length, c.remote, c.error_frames, c.fd_on_classic, c.decode_errors,
                c.stale_alive, c.clamped, c.non_finite_outputs)
        if seen != self._last_seen:
            if any(a != b for a, b in zip(seen[1:], self._last_seen[1:])):
                LOG.warning("receive path: %s", self.log_summary())
            else:  # only unrelated ids: normal on a shared bus
                LOG.debug("receive path: %s", self.log_summary())
            self._last_seen = seen

    def _clamped(self, slot: _InputSlot) -> None:
        c = self.counters
        c.clamped += 1
        c.clamped_by_input[slot.name] = c.clamped_by_input.get(slot.name, 0) + 1
        self._diag_flags |= DIAG_INPUT_CLAMPED

    def inputs(self, now_s: float) -> dict[str, float]:
        """The newest value of every mapped input at ``now_s``, timeouts applied.

        Recomputed only when a frame was accepted since the last call or a
        timeout may have expired; otherwise a copy of the last result.
        """
        if self._t0 is None:
            self._t0 = now_s
        if self._dirty or not (self._valid_from <= now_s <= self._valid_until):
            self._recompute(now_s)
        out = dict(self._cache)
        if now_s >= self._next_summary:
            self._log_counters(now_s)
        lin = self._lin_rx
        if lin is not None:
            since = lin.fresh_s if lin.fresh_s is not None else self._t0
            age = now_s - since
            out[LIN_AGE_INPUT] = age if age > 0.0 else 0.0
        return out

    def _recompute(self, now_s: float) -> None:
        out: dict[str, float] = {}
        flags = 0
        changed = False
        until = math.inf
        for slot in self._slots:
            fresh = slot.rx.fresh_s  # type: ignore[union-attr]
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
                expiry = fresh + slot.timeout_s
                until = min(until, expiry)
        if changed:
            self.timed_out = frozenset(s.name for s in self._slots if s.timed_out)
            if self.timed_out and now_s >= self._next_log:
                self._next_log = now_s + _LOG_EVERY_S
                LOG.info("inputs timed out: %s", ", ".join(sorted(self.timed_out)))
        self.timeout_flags = flags
        self._cache = out
        self._dirty = False
        self._valid_from = now_s
        self._valid_until = until

    # -- send --------------------------------------------------------------

    def frames_due(
        self,
        tick: int,
        frame_s: float,
        outputs: Mapping[str, float],
        status: SimStatus | None = None,
        timestamp: float | None = None,
    ) -> list[tuple[str, can.Message]]:
        """``(role, frame)`` for every simulator message due at ``tick``.

        ``timestamp`` stamps the frames (default ``tick * frame_s``).
        """
        if frame_s != self._frame_s:
            self._frame_s = frame_s
            self._frame_ns = frame_ns_of(frame_s)
            self._rescan()
        if tick < self._next_due_tick:
            return []
        frame_ns = self._frame_ns
        ts = tick * frame_s if timestamp is None else timestamp
        out: list[tuple[str, can.Message]] = []
        next_due = tick + 1_000_000_000
        for tx in self._tx:
            nt = tx.next_tick
            if nt <= tick:
                grid = tx.grid
                due = grid.due(tick, frame_ns)
                nt = tx.next_tick = grid.next_tick(frame_ns)
            else:
                due = False
            if nt < next_due:  # noqa: PLR1730 - a compare is cheaper than min() per message
                next_due = nt
            if not due:
                continue
            if tx.kind == "outputs":
                values = self._output_values(tx, outputs)
            elif tx.kind == "status":
                values = self._status_values(tx, status or SimStatus())
            else:
                values = self._diag_values(tx, status or SimStatus())
            try:
                data = tx.encode(values)
            except CodecError:
                self.counters.non_finite_outputs += 1
                continue
            out.append((tx.role, make_frame(tx.message, data, ts)))
            self.counters.sent += 1
        self._next_due_tick = next_due
        return out

    def rehearse(self) -> None:
        """Encode the output message due next, with the values it last sent, and keep nothing.

        No counter, alive counter, schedule or last value changes: this only
        brings the send path's code and data into the CPU caches (the loop's
        warm-up, ``runtime.warmup_s``).
        """
        txs = self._tx_outputs
        if not txs:
            return
        tx = min(txs, key=attrgetter("next_tick"))
        values = tx.base.copy()
        for slot in tx.slots:
            values[slot.pos] = slot.last  # finite and in range: what the frame would fall back to
        make_frame(tx.message, tx.layout.pack(values), 0.0)

    def _output_values(self, tx: TxMessage, outputs: Mapping[str, float]) -> list[float]:
        values = tx.base.copy()
        c = self.counters
        for slot in tx.slots:
            v = outputs.get(slot.output, math.nan) / slot.factor
            if not isfinite(v):
                c.non_finite_outputs += 1
                self._diag_flags |= DIAG_OUTPUT_REPLACED
                v = slot.last
            elif v < slot.lo:
                v = slot.lo
                c.output_clamped += 1
            elif v > slot.hi:
                v = slot.hi
                c.output_clamped += 1
            slot.last = v
            values[slot.pos] = v
        return values

    def _status_values(self, tx: TxMessage, status: SimStatus) -> list[float]:
        source = {
            "overruns": status.overruns,
            "worst_compute_us": status.worst_compute_us,
            "fault_flags": status.fault_flags,
            "timeout_flags": self.timeout_flags,
        }
        return self._saturated(tx, source, wrap=False)

    def _diag_values(self, tx: TxMessage, status: SimStatus) -> list[float]:
        c = self.counters
        source = {
            "flags": self._diag_flags,
            "malformed": c.malformed,
            "remote": c.remote,
            "error_frames": c.error_frames,
            "fd_frames": c.fd_on_classic,
            "unknown_ids": c.unknown_id,
            "value_faults": c.clamped + c.non_finite_outputs,
            "bus_errors": status.bus_errors,
        }
        self._diag_flags = 0
        return self._saturated(tx, source, wrap=True)

    @staticmethod
    def _saturated(tx: TxMessage, source: Mapping[str, float], wrap: bool) -> list[float]:
        values = tx.base.copy()
        for slot in tx.slots:
            v = float(source[slot.output])
            if not math.isfinite(v):
                v = slot.lo
            if wrap and v > slot.hi:
                v = v % (slot.hi + 1.0)
            values[slot.pos] = min(max(v, slot.lo), slot.hi)
        return values

    def reset_schedule(self) -> None:
        """Start every send schedule again at tick 0 (alive counters keep counting)."""
        for tx in self._tx:
            tx.grid.reset()
        self._rescan()

    def _rescan(self) -> None:
        """Check every grid again at the next tick (after a reset or a new frame length)."""
        for tx in self._tx:
            tx.next_tick = 0
        self._next_due_tick = 0

    def log_summary(self) -> str:
        """One line of the receive counters, for logs and exit summaries."""
        c = self.counters
        return (
            f"frames {c.frames}, accepted {c.accepted}, unknown id {c.unknown_id}, wrong length "
            f"{c.wrong_length}, remote {c.remote}, error {c.error_frames}, fd-on-classic {c.fd_on_classic}, "
            f"decode errors {c.decode_errors}, stale alive {c.stale_alive}, clamped {c.clamped}, "
            f"non-finite outputs {c.non_finite_outputs}, sent {c.sent}"
        )


def base_dir_of(source: str) -> Path:
    """The folder relative paths of a parameter file are resolved in."""
    p = Path(source)
    if source.startswith("<") or not p.exists():
        return Path.cwd()
    return p.resolve().parent

