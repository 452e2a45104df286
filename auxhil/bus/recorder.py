"""Recording every frame to a log file in any format python-can writes, off the frame.

:class:`Recorder` chooses the format by the file's extension (``.asc``,
``.blf``, ``.log``, ``.csv``, ``.trc``, ``.mf4``, ``.asc.gz`` ...) and rotates
by size with ``max_bytes`` (see :class:`~auxhil.bus.logfile.LogFile`, which
also says what a failed write does).

The loop only enqueues: :meth:`Recorder.record` appends the frame to a bounded
queue (a ``deque`` append, ~0.1 us); when the queue holds ``queue_frames``
frames, the frame is dropped and counted.  A writer thread takes the frames
off the queue, hands them to the python-can writer and commits the file at
least every ``flush_interval_s`` (on a kill -9, at most that much is lost).
:meth:`Recorder.close` writes what is queued and finishes the file (an
``.mf4`` is converted from its spool then).

The writer thread must not hold up the loop on the GIL:

* it writes in the loop's slack: the daemon calls :meth:`Recorder.kick` at
  the end of its housekeeping, right before the loop sleeps (every
  ``KICK_EVERY`` frames), and the writer then writes for at most
  ``slack_s`` (0.4 ms of the 1.6 ms frame) from the kick, while the loop
  sleeps and the GIL is free; a writer that wakes too late for the slack
  waits for the next kick.  Without kicks (a stalled loop, a recorder used on
  its own) it wakes every ``poll_s`` and holds the GIL in slices of at most
  ``SLICE_S`` (0.1 ms), sleeping ``YIELD_S`` between them, so that a frame
  never waits the interpreter's 5 ms switch interval for it;
* it runs at the loop's priority (``priority``, the daemon's
  ``runtime.realtime_priority``: SCHED_FIFO at the same level), so that a
  CPU-bound process the loop preempts cannot preempt the writer while it holds
  the GIL and leave the loop waiting behind it (a priority inversion).

The first keeps the writer off the frame's GIL time, the second keeps a busy
machine from stretching the writer's slices.  The writer is not pinned to
``runtime.cpu_affinity``: it may run on another core.
"""

from __future__ import annotations

import collections
import logging
import os
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import can

from auxhil.bus.logfile import LogFile

LOG = logging.getLogger(__name__)

#: frames the queue holds before frames are dropped (about 20 s of the shipped daemon's traffic)
QUEUE_FRAMES = 32_768
#: longest the writer holds the GIL in one go without kicks, s; then it sleeps YIELD_S
SLICE_S = 100e-6
YIELD_S = 50e-6
#: the daemon kicks the writer every this many frames (a power of two)
KICK_EVERY = 4
#: more queued than this (a writer that keeps missing the slack): written in slices without waiting for kicks
BACKLOG_FRAMES = 4096


@dataclass(frozen=True)
class RecorderCounters:
    """What a recording did, frames."""

    #: handed to :meth:`Recorder.record` and queued
    enqueued: int
    #: in the file (as of the writer's last commit)
    written: int
    #: not queued: the queue was full
    dropped: int
    #: failed writes (the first ``OSError`` ends the recording) and frames the format refused
    write_errors: int
    #: queued but never in the file: handed to the writer after a failed write
    unwritten: int

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


def _set_priority(priority: int) -> None:
    """SCHED_FIFO ``priority`` for the calling thread (no-op at 0; the daemon already warned if it cannot)."""
    if priority <= 0:
        return
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))  # 0: this thread (Linux)
    except (OSError, AttributeError) as err:
        LOG.debug("recorder writer: could not set SCHED_FIFO %d: %s", priority, err)


class Recorder:
    """Records frames to ``path`` through a writer thread; see the module doc."""

    def __init__(
        self,
        path: str | Path,
        max_bytes: int | None = None,
        flush_interval_s: float = 1.0,
        *,
        queue_frames: int = QUEUE_FRAMES,
        priority: int = 0,
        poll_s: float = 0.1,
        slack_s: float = 0.4e-3,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.file = LogFile(path, max_bytes)
        self.path = self.file.path
        self.flush_interval_s = flush_interval_s
        self.queue_frames = queue_frames
        self.priority = priority
        self.poll_s = poll_s
        self.slack_s = slack_s
        self._clock = clock
        self._kick_until = 0.0
        self._queue: collections.deque[can.Message] = collections.deque()
        self._enqueued = 0
        self._dropped = 0
        self._wake = threading.Event()
        self._stopping = False
        self._requests: list[threading.Event] = []
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="auxhil-recorder", daemon=True)
        self._thread.start()

    # -- the loop's side ---------------------------------------------------

    def record(self, msg: can.Message) -> None:
        """Queue one frame (sent or received) for the writer; drop and count it when the queue is full."""
        if len(self._queue) < self.queue_frames:
            self._queue.append(msg)
            self._enqueued += 1
        else:
            self._dropped += 1

    def kick(self) -> None:
        """Between frames, right before the loop sleeps: the writer may write for ``slack_s`` from now."""
        self._kick_until = time.perf_counter() + self.slack_s
        self._wake.set()

    # -- counters ----------------------------------------------------------

    @property
    def frames(self) -> int:
        """Frames in the file (as of the writer's last commit)."""
        return self.file.written

    @property
    def errors(self) -> int:
        return self.file.write_errors

    def counters(self) -> RecorderCounters:
        return RecorderCounters(
            enqueued=self._enqueued,
            written=self.file.written,
            dropped=self._dropped,
            write_errors=self.file.write_errors,
            unwritten=self.file.unwritten,
        )

    @property
    def native_id(self) -> int | None:
        """The writer thread's kernel id (for its scheduling policy)."""
        return self._thread.native_id

    # -- the writer thread -------------------------------------------------

    def sync(self, timeout_s: float = 10.0) -> bool:
        """Wait until what was queued so far is written and committed; False on a time-out."""
        if not self._thread.is_alive():
            return False
        done = threading.Event()
        self._requests.append(done)
        self._wake.set()
        return done.wait(timeout_s)

    def _run(self) -> None:
        _set_priority(self.priority)
        last = self._clock()
        while True:
            self._wake.wait(self.poll_s)
            self._wake.clear()
            stopping = self._stopping
            until, self._kick_until = self._kick_until, 0.0
            if until and not stopping and len(self._queue) < BACKLOG_FRAMES:
                self._drain_until(until)
            else:
                self._drain()
            now = self._clock()
            requests = self._requests
            if requests or stopping or now - last >= self.flush_interval_s:
                self.file.commit()
                last = now
                self._requests = []
                for done in requests:
                    done.set()
            if stopping:
                return

    def _drain_until(self, until: float) -> None:
        """Write what is queued until ``until`` (perf_counter), in the loop's slack after a kick."""
        queue = self._queue
        pop = queue.popleft
        write = self.file.write
        clock = time.perf_counter
        if clock() >= until:  # woke too late for this slack: the next kick
            return
        while queue:
            write(pop())
            if clock() >= until:
                return

    def _drain(self) -> None:
        """Write what is queued, in slices of at most ``SLICE_S`` of GIL time (see the module doc)."""
        queue = self._queue
        pop = queue.popleft
        write = self.file.write
        clock = time.perf_counter
        sleep = time.sleep
        t_slice = clock()
        n = 0
        while queue:  # only this thread pops: a non-empty queue stays non-empty until popped
            write(pop())
            n += 1
            if not n & 7 and clock() - t_slice > SLICE_S:
                sleep(YIELD_S)
                t_slice = clock()

    # -- life cycle ----------------------------------------------------------

    def close(self) -> None:
        """Write what is queued, finish the file (idempotent), log the counts."""
        if self._closed:
            return
        self._closed = True
        self._stopping = True
        self._wake.set()
        self._thread.join()
        self._drain()  # anything queued after the thread's last look (the loop has stopped)
        self.file.close()
        c = self.counters()
        line = (
            f"recorded {c.written} frames to {self.file.file_path} (queued {c.enqueued}, dropped {c.dropped}, "
            f"write errors {c.write_errors})"
        )
        if c.write_errors or c.dropped or c.unwritten:
            LOG.warning("%s", line)
        else:
            LOG.info("%s", line)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
