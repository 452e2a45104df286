"""Clocks for the real-time loop: one abstract seam, a real one and a fake one.

Every deadline in auxhil is *absolute* (``start + k * frame_s``), so the only
sleep a clock offers is :meth:`Clock.sleep_until`.  A late wake-up never
shifts the following deadlines; a sleep that returns early (signal, spurious
wake-up) is simply repeated until the deadline is reached.

* :class:`MonotonicClock` reads ``CLOCK_MONOTONIC`` and sleeps with
  ``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`` through ctypes where the
  C library has it (Linux); elsewhere it falls back to ``time.sleep`` of the
  remaining time, recomputed from the absolute deadline on every wake-up.
  An optional spin (``spin_s``) sleeps until shortly before the deadline and
  busy-waits the rest, trading CPU for less wake-up jitter;
  :meth:`Clock.spin_until` busy-waits all the way (after the loop's warm-up).
* :class:`FakeClock` is for tests: time moves only through
  :meth:`FakeClock.sleep_until` and :meth:`FakeClock.advance`.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import math
import time
from abc import ABC, abstractmethod

LOG = logging.getLogger(__name__)

_CLOCK_MONOTONIC = 1  # linux/time.h
_TIMER_ABSTIME = 1  # linux/time.h
_EINTR = 4


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


class Clock(ABC):
    """A monotonic time source with an absolute-deadline sleep."""

    #: True when time passes by itself while the process waits (a real clock): only then can
    #: a warm-up before the deadline (``runtime.warmup_s``) help
    wall_clock: bool = True

    @abstractmethod
    def now(self) -> float:
        """Monotonic time, s (arbitrary origin, never goes back)."""

    @abstractmethod
    def sleep_until(self, deadline: float) -> None:
        """Return at or after the absolute time ``deadline`` (at once if it has passed)."""

    def spin_until(self, deadline: float) -> None:
        """Like :meth:`sleep_until`, but without giving up the CPU where the clock can (busy-wait)."""
        self.sleep_until(deadline)


def _load_clock_nanosleep() -> ctypes._CFuncPtr | None:  # type: ignore[name-defined]
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6", use_errno=True)
        fn = libc.clock_nanosleep
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(_Timespec), ctypes.POINTER(_Timespec)]
    fn.restype = ctypes.c_int
    return fn


class MonotonicClock(Clock):
    """``CLOCK_MONOTONIC`` with an absolute-time sleep (see the module notes).

    ``spin_s`` (s, >= 0): wake this long before the deadline and busy-wait the
    rest.  ``use_nanosleep=False`` forces the portable fallback.
    """

    def __init__(self, spin_s: float = 0.0, use_nanosleep: bool = True) -> None:
        if not (spin_s >= 0.0 and math.isfinite(spin_s)):
            raise ValueError(f"spin_s: expected a number >= 0, but got {spin_s!r}")
        self.spin_s = float(spin_s)
        self._nanosleep = _load_clock_nanosleep() if use_nanosleep else None
        self._ts = _Timespec()
        self._ts_ref = ctypes.byref(self._ts)
        # time.monotonic() is CLOCK_MONOTONIC on Linux, the same clock clock_nanosleep waits on
        self._now = time.monotonic

    @property
    def absolute_sleep(self) -> bool:
        """True when ``clock_nanosleep(TIMER_ABSTIME)`` is in use."""
        return self._nanosleep is not None

    def now(self) -> float:
        return self._now()

    def sleep_until(self, deadline: float) -> None:
        now = self._now
        wake = deadline - self.spin_s
        fn = self._nanosleep
        if fn is not None:
            if now() < wake:
                ts = self._ts
                sec = math.floor(wake)
                ts.tv_sec = int(sec)
                ts.tv_nsec = min(999_999_999, int((wake - sec) * 1e9))
                # EINTR (a signal arrived; its Python handler runs between these calls):
                # sleep again towards the same absolute deadline
                while fn(_CLOCK_MONOTONIC, _TIMER_ABSTIME, self._ts_ref, None) == _EINTR and now() < wake:
                    pass
        else:
            remaining = wake - now()
            while remaining > 0.0:
                time.sleep(remaining)
                remaining = wake - now()
        while now() < deadline:  # spin (or the last nanoseconds of a rounded deadline)
            pass

    def spin_until(self, deadline: float) -> None:
        now = self._now
        while now() < deadline:
            pass


class FakeClock(Clock):
    """A clock for tests: time advances only through :meth:`sleep_until` and :meth:`advance`."""

    wall_clock = False

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)
        #: how many times :meth:`sleep_until` was called
        self.sleeps = 0

    def now(self) -> float:
        return self._t

    def sleep_until(self, deadline: float) -> None:
        self.sleeps += 1
        self._t = max(self._t, deadline)

    def advance(self, seconds: float) -> None:
        """Move time forward by ``seconds`` (>= 0), e.g. to model a slow frame."""
        if not seconds >= 0.0:
            raise ValueError(f"expected seconds >= 0, but got {seconds!r}")
        self._t += seconds
