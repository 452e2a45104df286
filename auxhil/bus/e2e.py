"""AUTOSAR end-to-end protection of CAN frames: profiles P02 and P05.

A protected message carries a CRC and a sequence counter at fixed places:

======  ==========================  ============================  ===================
profile CRC                         counter                       data id
======  ==========================  ============================  ===================
P02     byte 0, CRC-8H2F            low nibble of byte 1, 0..15   ``data_ids[counter]``,
                                                                  16 entries of 8 bit
P05     bytes 0-1, low byte first,  byte 2, 0..255                ``data_id``, 16 bit
        CRC-16/CCITT-FALSE
======  ==========================  ============================  ===================

The CRC covers the payload after the CRC bytes and then the data id (P05: low
byte, high byte), exactly as ``cantools.autosar.end_to_end`` computes it, and
this module calls cantools for it.  The counter starts at 0 and steps by one
per sent frame, wrapping to 0 after 15 (P02) or 255 (P05).

Sent frames go through a :class:`Protector`: the frame is encoded first (the
counter and CRC signals at any value), then the counter is written, then the
CRC over the result.  Received frames go through a :class:`Checker`, which
keeps the last counter per message and returns an :class:`E2ECheck` saying
whether the frame may be used, in the terms of AUTOSAR's profile-check status:

* ``WRONG_LENGTH``/``WRONG_CRC``: the frame is not used, the counter not updated;
* ``REPEATED``: the counter did not move (delta 0): not new data, not used;
* ``WRONG_SEQUENCE``: the counter jumped by more than ``max_delta_counter``:
  not used, but the checker re-synchronises on it;
* ``OK`` (delta 1, or the first frame) and ``OK_SOME_LOST`` (delta
  2..``max_delta_counter``): used;
* ``NO_NEW_DATA``: :meth:`Checker.poll` found no usable frame for ``timeout_s``.

The CRCs are computed from 256-entry tables (:func:`crc8h2f`, :func:`crc16_ccitt`):
cantools' own functions (through crccheck) work bit by bit: protecting an 8-byte
frame took 23 us (P02) and 35 us (P05) with them, 5 and 6 us with the tables
(timeit, this machine), several times per frame on the hot path.  The tests hold
them equal to ``compute_profile2_crc``/``compute_profile5_crc`` on every single
byte, every data id and random payloads.

The specs are frozen and built once at start from the mapping entry
(:func:`e2e_spec`, keys ``profile`` with ``data_ids`` or ``data_id``) and the
message's layout in the DBC (:func:`find_layout`); the protector and checker are
small state objects, one per message.
"""

from __future__ import annotations

import difflib
import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from cantools.database.can import Message

from auxhil.errors import CodecError


def _table(poly: int, bits: int) -> tuple[int, ...]:
    """The byte-wise table of an MSB-first CRC of ``bits`` with polynomial ``poly``."""
    top, mask = 1 << (bits - 1), (1 << bits) - 1
    table = []
    for byte in range(256):
        crc = byte << (bits - 8)
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & mask if crc & top else (crc << 1) & mask
        table.append(crc)
    return tuple(table)


_CRC8H2F = _table(0x2F, 8)
_CRC16_CCITT = _table(0x1021, 16)


def crc8h2f(data: bytes | bytearray | memoryview, crc: int = 0xFF) -> int:
    """CRC-8H2F (polynomial 0x2F) of ``data`` from the register value ``crc``, before the final XOR."""
    table = _CRC8H2F
    for byte in data:
        crc = table[crc ^ byte]
    return crc


def crc16_ccitt(data: bytes | bytearray | memoryview, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT (polynomial 0x1021, no reflection, no final XOR) of ``data`` from ``crc``."""
    table = _CRC16_CCITT
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[(crc >> 8) ^ byte]
    return crc


class E2EProfile(enum.Enum):
    P02 = "P02"
    P05 = "P05"

    @property
    def counter_modulus(self) -> int:
        return 16 if self is E2EProfile.P02 else 256

    @property
    def min_length(self) -> int:
        """The shortest payload cantools computes the CRC for."""
        return 2 if self is E2EProfile.P02 else 4


class E2EStatus(enum.Enum):
    """The outcome of checking one received frame (or of a timeout poll)."""

    OK = "ok"
    OK_SOME_LOST = "ok_some_lost"
    REPEATED = "repeated"
    WRONG_SEQUENCE = "wrong_sequence"
    WRONG_CRC = "wrong_crc"
    WRONG_LENGTH = "wrong_length"
    NO_NEW_DATA = "no_new_data"

    @property
    def usable(self) -> bool:
        """Whether a frame with this status may be used."""
        return self in (E2EStatus.OK, E2EStatus.OK_SOME_LOST)


@dataclass(frozen=True)
class E2ESpec:
    """The E2E protection of one message."""

    #: the message's name, for error messages
    message: str
    profile: E2EProfile
    #: P02: the 16 data ids (8 bit) indexed by the counter; P05: one data id (16 bit)
    data_ids: tuple[int, ...]
    #: bytes; the frame's length, all of it protected
    length: int
    #: the largest counter step still accepted (AUTOSAR MaxDeltaCounter): 1 = any lost frame is a wrong sequence
    max_delta_counter: int = 1
    #: s; a checker reports NO_NEW_DATA after this long without a frame with a good CRC; None = never
    timeout_s: float | None = None

    def __post_init__(self) -> None:
        want = 16 if self.profile is E2EProfile.P02 else 1
        top = 0xFF if self.profile is E2EProfile.P02 else 0xFFFF
        if len(self.data_ids) != want or not all(0 <= d <= top for d in self.data_ids):
            raise CodecError(
                f"{self.message}: expected {want} data id(s) in 0..0x{top:X} for {self.profile.value}, "
                f"but got {list(self.data_ids)}"
            )
        if self.length < self.profile.min_length or self.length > 64:
            raise CodecError(f"{self.message}: expected a length of {self.profile.min_length}..64 bytes for "
                             f"{self.profile.value}, but got {self.length}")
        if not 1 <= self.max_delta_counter < self.profile.counter_modulus:
            raise CodecError(f"{self.message}: expected max_delta_counter in 1..{self.profile.counter_modulus - 1}, "
                             f"but got {self.max_delta_counter}")

    def counter_of(self, payload: bytes | bytearray) -> int:
        return payload[1] & 0x0F if self.profile is E2EProfile.P02 else payload[2]

    def crc_of(self, payload: bytes | bytearray) -> int:
        """The CRC the payload carries."""
        return payload[0] if self.profile is E2EProfile.P02 else payload[0] | payload[1] << 8

    def compute_crc(self, payload: bytes | bytearray) -> int:
        """The CRC the payload should carry: cantools' profile 2 or 5 CRC over it and the data id."""
        if len(payload) < self.profile.min_length:  # cantools' minimum; the spec's own check makes it unreachable
            raise CodecError(f"{self.message}: expected at least {self.profile.min_length} bytes, "
                             f"but got {len(payload)}")
        if self.profile is E2EProfile.P02:
            data_id = self.data_ids[payload[1] & 0x0F]
            return crc8h2f(bytes((data_id,)), crc8h2f(memoryview(payload)[1:])) ^ 0xFF
        data_id = self.data_ids[0]
        return crc16_ccitt(bytes((data_id & 0xFF, data_id >> 8)), crc16_ccitt(memoryview(payload)[2:]))

    def apply(self, payload: bytes | bytearray, counter: int) -> bytes:
        """``payload`` with ``counter`` written and then the CRC over it."""
        if len(payload) != self.length:
            raise CodecError(f"{self.message}: expected {self.length} bytes to protect, but got {len(payload)}")
        out = bytearray(payload)
        if self.profile is E2EProfile.P02:
            out[1] = (out[1] & 0xF0) | (counter & 0x0F)
            out[0] = self.compute_crc(out)
        else:
            out[2] = counter & 0xFF
            crc = self.compute_crc(out)
            out[0], out[1] = crc & 0xFF, crc >> 8
        return bytes(out)


class Protector:
    """The sender's state for one message: the counter of the next frame."""

    def __init__(self, spec: E2ESpec) -> None:
        self.spec = spec
        #: the counter the next frame carries
        self.counter = 0

    def protect(self, payload: bytes | bytearray) -> bytes:
        """The encoded frame with its counter and CRC; the counter then steps by one, modulo the profile's range."""
        out = self.spec.apply(payload, self.counter)
        self.counter = (self.counter + 1) % self.spec.profile.counter_modulus
        return out


@dataclass(frozen=True)
class E2ECheck:
    """The result of checking one frame: its status and the counter it carried (None: too short to say)."""

    status: E2EStatus
    counter: int | None

    @property
    def usable(self) -> bool:
        """Whether the frame may be used."""
        return self.status.usable


@dataclass
class Checker:
    """The receiver's state for one message: the last good counter and the counts per status."""

    spec: E2ESpec
    #: counter of the last frame with a good CRC; None before the first one
    last_counter: int | None = None
    #: s; when the last usable frame arrived; None before the first one
    last_used_s: float | None = None
    #: frames (and timeout episodes) per status since start
    counts: dict[E2EStatus, int] = field(default_factory=lambda: dict.fromkeys(E2EStatus, 0))
    _timed_out: bool = field(default=False, init=False, repr=False)

    def check(self, payload: bytes | bytearray, t: float) -> E2ECheck:
        """Check a frame received at time ``t`` (s)."""
        result = self._classify(payload)
        self.counts[result.status] += 1
        if result.status not in (E2EStatus.WRONG_CRC, E2EStatus.WRONG_LENGTH):
            self.last_counter = result.counter
        if result.usable:
            self.last_used_s = t
            self._timed_out = False
        return result

    def _classify(self, payload: bytes | bytearray) -> E2ECheck:
        spec = self.spec
        if len(payload) != spec.length:
            return E2ECheck(E2EStatus.WRONG_LENGTH, None)
        counter = spec.counter_of(payload)
        if spec.crc_of(payload) != spec.compute_crc(payload):
            return E2ECheck(E2EStatus.WRONG_CRC, counter)
        if self.last_counter is None:
            return E2ECheck(E2EStatus.OK, counter)
        delta = (counter - self.last_counter) % spec.profile.counter_modulus
        if delta == 0:
            return E2ECheck(E2EStatus.REPEATED, counter)
        if delta == 1:
            return E2ECheck(E2EStatus.OK, counter)
        if delta <= spec.max_delta_counter:
            return E2ECheck(E2EStatus.OK_SOME_LOST, counter)
        return E2ECheck(E2EStatus.WRONG_SEQUENCE, counter)

    def poll(self, t: float, started_s: float = 0.0) -> E2EStatus | None:
        """NO_NEW_DATA when no usable frame came for ``timeout_s`` up to ``t`` (counted once per episode).

        Repeated frames (a frozen counter) and wrong ones do not hold the
        timeout off.  Before the first frame the timeout runs from ``started_s``.
        """
        timeout = self.spec.timeout_s
        if timeout is None:
            return None
        since = self.last_used_s if self.last_used_s is not None else started_s
        if t - since <= timeout:
            return None
        if not self._timed_out:
            self._timed_out = True
            self.counts[E2EStatus.NO_NEW_DATA] += 1
        return E2EStatus.NO_NEW_DATA

    @property
    def failed(self) -> int:
        """Frames not used since start: everything but OK and OK_SOME_LOST."""
        return sum(n for status, n in self.counts.items() if not status.usable and status is not E2EStatus.NO_NEW_DATA)


@dataclass(frozen=True)
class E2ELayout:
    """The DBC signals that hold a protected message's CRC and counter."""

    crc_signal: str
    counter_signal: str


#: (start bit, length in bits) of the CRC and the counter, little-endian, per profile
_LAYOUT = {E2EProfile.P02: ((0, 8), (8, 4)), E2EProfile.P05: ((0, 16), (16, 8))}


def find_layout(key: str, spec: E2ESpec, message: Message) -> tuple[E2ELayout | None, list[str]]:
    """The CRC and counter signals of a cantools message where ``spec``'s profile puts them, or the problems."""
    (crc_at, crc_bits), (counter_at, counter_bits) = _LAYOUT[spec.profile]
    problems: list[str] = []
    if message.length != spec.length:
        problems.append(f"{key}: expected the message length {spec.length} bytes, but got {message.length}")
    found: list[str] = []
    for what, start, bits in (("CRC", crc_at, crc_bits), ("counter", counter_at, counter_bits)):
        match = [s.name for s in message.signals
                 if s.start == start and s.length == bits and s.byte_order == "little_endian" and not s.is_signed]
        if match:
            found.append(match[0])
        else:
            problems.append(
                f"{key}: expected an unsigned little-endian {bits}-bit {what} signal at bit {start} of "
                f"{message.name} for {spec.profile.value}, but got none"
            )
    if problems:
        return None, problems
    return E2ELayout(found[0], found[1]), []


_KEYS = ("profile", "data_ids", "data_id", "max_delta_counter", "timeout_s")


def _int_in(value: object, low: int, high: int) -> int | None:
    """``value`` when it is an integer (not a bool) in ``low..high``, else None."""
    if isinstance(value, int) and not isinstance(value, bool) and low <= value <= high:
        return value
    return None


def _hint(name: str, choices: tuple[str, ...] | list[str]) -> str:
    close = difflib.get_close_matches(name, list(choices), n=1)
    return f" (did you mean {close[0]}?)" if close else ""


def _profile(key: str, value: object, problems: list[str]) -> E2EProfile | None:
    names = [p.value for p in E2EProfile]
    if isinstance(value, str) and value in names:
        return E2EProfile(value)
    problems.append(f"{key}.profile: expected one of {', '.join(names)}, but got {value!r}{_hint(str(value), names)}")
    return None


def _data_ids(key: str, profile: E2EProfile, entry: Mapping[str, object], problems: list[str]) -> tuple[int, ...]:
    if profile is E2EProfile.P02:
        raw = entry.get("data_ids")
        ids = [_int_in(d, 0, 0xFF) for d in raw] if isinstance(raw, list | tuple) else []
        if "data_id" in entry:
            problems.append(f"{key}.data_id: expected data_ids (16 entries) for P02, but got data_id")
        if len(ids) != 16 or None in ids:
            problems.append(f"{key}.data_ids: expected a list of 16 integers 0..255 (one per counter value), "
                            f"but got {raw!r}")
            return ()
        return tuple(d for d in ids if d is not None)
    one = _int_in(entry.get("data_id"), 0, 0xFFFF)
    if "data_ids" in entry:
        problems.append(f"{key}.data_ids: expected data_id (one 16-bit id) for P05, but got data_ids")
    if one is None:
        problems.append(f"{key}.data_id: expected an integer 0..65535, but got {entry.get('data_id')!r}")
        return ()
    return (one,)


def _timeout(key: str, value: object, problems: list[str]) -> float | None:
    if value is None:
        return None
    # range (0, 3600] s: a protected message silent for an hour is gone for any test run
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value) and 0 < value <= 3600:
        return float(value)
    problems.append(f"{key}.timeout_s: expected a time in (0, 3600] s or null, but got {value!r}")
    return None


def e2e_spec(key: str, message: str, length: int, entry: Mapping[str, object]) -> tuple[E2ESpec | None, list[str]]:
    """The spec of a mapping's E2E entry (``{profile: P05, data_id: 0x1234}``), or the problems with it.

    ``key`` is the entry's key path for the messages, ``length`` the message's
    length in the DBC.
    """
    problems = [
        f"{key}.{name}: expected one of {', '.join(_KEYS)}, but got an unknown key{_hint(name, _KEYS)}"
        for name in entry if name not in _KEYS
    ]
    profile = _profile(key, entry.get("profile"), problems)
    top = (profile.counter_modulus if profile else 16) - 1
    delta = _int_in(entry.get("max_delta_counter", 1), 1, top)
    if delta is None:
        problems.append(f"{key}.max_delta_counter: expected an integer 1..{top}, "
                        f"but got {entry.get('max_delta_counter')!r}")
    timeout = _timeout(key, entry.get("timeout_s"), problems)
    if profile is None:
        return None, problems
    ids = _data_ids(key, profile, entry, problems)
    if length < profile.min_length:
        problems.append(f"{key}: expected a message of at least {profile.min_length} bytes for {profile.value}, "
                        f"but got {length}")
    if problems or delta is None:
        return None, problems
    return E2ESpec(message, profile, ids, length, delta, timeout), []
