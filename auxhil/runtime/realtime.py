"""Process-level real-time settings: scheduling, CPU affinity, memory lock, the garbage-collector policy.

:func:`apply_realtime` applies ``runtime.realtime_priority``,
``runtime.cpu_affinity`` and ``runtime.lock_memory`` once at start and reports
what could not be applied (the daemon goes on without it).

Every Python thread of the daemon takes the interpreter's lock (GIL) the
loop needs: a thread at normal priority holding it while burners preempt it
would keep the SCHED_FIFO loop waiting (a priority inversion).  So the
real-time priority is the loop's and its threads': :func:`apply_realtime`
gives it to every Python thread running then (the control server, the
recorder's writer), threads started later by the loop's thread inherit it
(the reload thread), and a thread started by another one calls
:func:`take_loop_priority` first.  Work that is heavy but not urgent runs out
of process at normal priority instead (the reload's child,
:mod:`auxhil.runtime.isolated`).

:class:`GcPolicy` is ``runtime.gc_freeze``: while the loop runs, everything
allocated at start is moved to the permanent generation and the automatic
collector is off, so that no collection lands inside a frame; the young
generations are collected between frames (:meth:`GcPolicy.collect_young`,
once per watchdog beat), and the previous state is restored at the end.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import logging
import os
import threading
from typing import Protocol

LOG = logging.getLogger(__name__)

_MCL_CURRENT = 1
_MCL_FUTURE = 2


class RealtimeSettings(Protocol):
    """The ``runtime`` fields :func:`apply_realtime` reads."""

    @property
    def cpu_affinity(self) -> tuple[int, ...]: ...

    @property
    def realtime_priority(self) -> int: ...

    @property
    def lock_memory(self) -> bool: ...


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


def _lock_memory() -> str | None:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
            errno = ctypes.get_errno()
            return (
                f"runtime.lock_memory: mlockall failed ({os.strerror(errno)}; needs CAP_IPC_LOCK "
                "or LimitMEMLOCK=infinity)"
            )
    except (OSError, AttributeError) as err:
        return f"runtime.lock_memory: mlockall unavailable: {err}"
    return None


#: the scheduling :func:`apply_realtime` gave the loop: ``[(policy, priority)]``, empty = normal
_LOOP_SCHEDULING: list[tuple[int, int]] = []


def loop_priority() -> int:
    """The SCHED_FIFO priority of the loop (and its threads), 0 = normal scheduling."""
    return _LOOP_SCHEDULING[0][1] if _LOOP_SCHEDULING else 0


def take_loop_priority() -> bool:
    """The calling thread at the loop's scheduling; call it first in a thread that takes the GIL.

    True when it was applied, False when the loop runs at normal priority (nothing to take) or the
    system refused (logged).  A thread started by the loop's thread after :func:`apply_realtime`
    has it already.
    """
    if not _LOOP_SCHEDULING:
        return False
    policy, priority = _LOOP_SCHEDULING[0]
    try:
        os.sched_setscheduler(0, policy, os.sched_param(priority))
    except (OSError, AttributeError) as err:
        LOG.warning("thread %s: could not take the loop's priority %d: %s", threading.current_thread().name,
                    priority, err)
        return False
    return True


def _share_priority(policy: int, priority: int) -> list[str]:
    """Give the loop's scheduling to every other Python thread running now."""
    problems = []
    me = threading.get_native_id()
    for thread in threading.enumerate():
        tid = thread.native_id
        if tid is None or tid == me or not thread.is_alive():
            continue
        try:
            os.sched_setscheduler(tid, policy, os.sched_param(priority))
        except ProcessLookupError:  # it ended meanwhile
            continue
        except OSError as err:
            problems.append(f"runtime.realtime_priority: thread {thread.name} stays at normal priority: {err}")
    return problems


def adopt_new_objects() -> None:
    """What was built off the frame (a reloaded plant) into the collector's permanent generation.

    Only while the automatic collector is off (:class:`GcPolicy`): the young collection between two
    frames would otherwise walk every object of the new plant once (~6 ms for a plant with a
    200 x 50 alternator map).  No-op while the collector is on.
    """
    if not gc.isenabled():
        gc.freeze()


def apply_realtime(runtime: RealtimeSettings) -> list[str]:
    """SCHED_FIFO (for the loop and its threads), CPU affinity and mlockall as configured.

    Returns what could not be applied.
    """
    problems: list[str] = []
    if runtime.cpu_affinity:
        try:
            os.sched_setaffinity(0, set(runtime.cpu_affinity))
        except (OSError, AttributeError) as err:
            problems.append(f"runtime.cpu_affinity: could not pin to {list(runtime.cpu_affinity)}: {err}")
    if runtime.realtime_priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(runtime.realtime_priority))
            _LOOP_SCHEDULING[:] = [(os.SCHED_FIFO, runtime.realtime_priority)]
            problems.extend(_share_priority(os.SCHED_FIFO, runtime.realtime_priority))
        except (OSError, AttributeError) as err:
            problems.append(
                f"runtime.realtime_priority: could not set SCHED_FIFO {runtime.realtime_priority} "
                f"(needs CAP_SYS_NICE or LimitRTPRIO): {err}"
            )
    if runtime.lock_memory:
        problem = _lock_memory()
        if problem is not None:
            problems.append(problem)
    for p in problems:
        LOG.warning("%s", p)
    return problems


class GcPolicy:
    """``runtime.gc_freeze``: no automatic collection while the loop runs (see the module notes)."""

    def __init__(self, freeze: bool) -> None:
        #: whether :meth:`freeze` takes over the collector
        self.enabled = freeze
        #: True between :meth:`freeze` and :meth:`restore`
        self.managed = False

    def freeze(self) -> None:
        """Collect once, freeze what exists, switch the automatic collector off (no-op unless enabled)."""
        if self.enabled and not self.managed:
            gc.collect()
            gc.freeze()
            gc.disable()
            self.managed = True

    def collect_young(self) -> None:
        """Between frames: collect the young generations (only while the policy manages the collector)."""
        if self.managed:
            gc.collect(1)

    def restore(self) -> None:
        """The automatic collector on again and the frozen objects back in the collected generations."""
        if self.managed:
            gc.enable()
            gc.unfreeze()
            self.managed = False
