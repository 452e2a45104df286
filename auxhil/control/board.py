"""The frame board: the latest frame in shared memory, written by the loop, read by the server's process.

The loop writes one record per frame (:meth:`FrameBoard.publish`, a few
microseconds, never waiting for a reader): the tick, the simulated time, the
hub's counters, every input and every output, as float64 at fixed places
(the names are fixed at start and known to both sides).  A reader
(:meth:`FrameBoard.read`) takes a consistent copy with a sequence lock: the
writer makes the sequence number odd, writes the record, makes it even
again; a reader copies the record between two reads of the number and tries
again when they differ or are odd (a writer stopped in the middle of a write
leaves the reader its last consistent copy).  The reader never blocks the
writer; the writer is never torn by a reader.  The sequence number is stored and
loaded as one aligned 8-byte word (an item of a memoryview cast to ``q``), never
by ``struct.pack_into``, which first zeroes the bytes it packs: a reader racing it
would read 0, "nothing published yet".  The three stores reach the memory in program
order on the machines the daemon runs on (x86, whose stores are not reordered).

The memory is an anonymous file (``memfd``) handed to the server's process
by descriptor: nothing named to clean up, freed when both sides closed it.
"""

from __future__ import annotations

import contextlib
import math
import mmap
import os
import struct
import time
from collections.abc import Mapping, Sequence
from operator import itemgetter
from typing import NamedTuple

#: the hub's counters carried with each frame, in this order
COUNTERS = ("frames", "commands", "rejected_full", "cancelled", "events", "queued")
#: the sequence number's bytes at the start of the memory
_SEQ_BYTES = 8
#: how long a reader waits for a write in progress to end before it takes the last frame it read, s: a
#: write takes microseconds, but a writer stopped in the middle of one (a VM whose vCPU the host descheduled,
#: a debugger) would hold it for as long as it is stopped, and the reader runs in the server's event loop
_WAIT_S = 0.002


class BoardFrame(NamedTuple):
    """One consistent copy of the board."""

    tick: int
    time_s: float
    #: the hub's counters (:data:`COUNTERS`)
    counters: dict[str, int]
    inputs: dict[str, float]
    outputs: dict[str, float]


class FrameBoard:
    """The record over a memory map of descriptor ``fd`` (``create`` sizes a new one)."""

    def __init__(self, fd: int, input_names: Sequence[str], output_names: Sequence[str],
                 defaults: Mapping[str, float] | None = None) -> None:
        self.fd = fd
        self.input_names = tuple(input_names)
        self.output_names = tuple(output_names)
        n = 2 + len(COUNTERS) + len(self.input_names) + len(self.output_names)
        self._record = struct.Struct(f"<{n}d")
        self.size = _SEQ_BYTES + self._record.size
        self._map = mmap.mmap(fd, self.size)
        #: the sequence number as one native 8-byte word: each store and load a single aligned access
        self._seq_word = memoryview(self._map)[:_SEQ_BYTES].cast("q")
        self._seq = 0
        self._inputs = itemgetter(*self.input_names) if len(self.input_names) > 1 else None
        self._outputs = itemgetter(*self.output_names) if len(self.output_names) > 1 else None
        #: every input at what it reads when a frame's mapping does not carry it (``defaults``: the plant's
        #: default, the value the plant stepped with); an input without one reads NaN
        self._fill = {n: (defaults or {}).get(n, math.nan) for n in self.input_names}
        #: a frame has come without every input: fill each one from ``_fill``
        self._merge = False
        #: the last consistent frame this side read
        self._last: BoardFrame | None = None

    @classmethod
    def create(cls, input_names: Sequence[str], output_names: Sequence[str],
               defaults: Mapping[str, float] | None = None) -> FrameBoard:
        """A new board on a new anonymous memory file (sequence 0: nothing published)."""
        fd = os.memfd_create("auxhil-frame", 0)  # not inherited; passed to the server's process by pass_fds
        n = 2 + len(COUNTERS) + len(input_names) + len(output_names)
        os.ftruncate(fd, _SEQ_BYTES + 8 * n)
        return cls(fd, input_names, output_names, defaults)

    # -- the loop's side -------------------------------------------------------

    def publish(self, tick: int, time_s: float, counters: Sequence[int], inputs: Mapping[str, float],
                outputs: Mapping[str, float]) -> None:
        """Write one frame (the loop, after the plant step); an input the frame did not name reads its default."""
        ins: Sequence[float]
        outs: Sequence[float]
        if self._merge:  # the frames do not carry every input: filled without an exception per frame
            inputs = {**self._fill, **inputs}
        try:
            ins = self._input_values(inputs)
        except KeyError:
            self._merge = True
            ins = self._input_values({**self._fill, **inputs})
        try:
            outs = self._outputs(outputs) if self._outputs is not None else [outputs[n] for n in self.output_names]
        except KeyError:
            outs = [outputs.get(n, math.nan) for n in self.output_names]
        seq = self._seq
        word = self._seq_word
        word[0] = seq + 1  # odd: a write in progress
        self._record.pack_into(self._map, _SEQ_BYTES, tick, time_s, *counters, *ins, *outs)
        word[0] = seq + 2
        self._seq = seq + 2

    def _input_values(self, inputs: Mapping[str, float]) -> Sequence[float]:
        return self._inputs(inputs) if self._inputs is not None else [inputs[n] for n in self.input_names]

    # -- the reader's side -------------------------------------------------------

    def read(self) -> BoardFrame | None:
        """The latest frame, consistent; None before the first one.

        While a write is in progress the reader tries again; if the write has not ended after
        :data:`_WAIT_S` (the writer was stopped in the middle of it), the last frame this reader read
        is the latest consistent one, and it is returned (None if it has read none).
        """
        m = self._map
        word = self._seq_word
        deadline = 0.0
        attempt = 0
        while True:
            before = word[0]
            if before == 0:
                return None
            if not before & 1:
                values = self._record.unpack_from(m, _SEQ_BYTES)
                if word[0] == before:
                    self._last = self._frame(values)
                    return self._last
            attempt += 1
            if attempt > 10:
                now = time.monotonic()
                if not deadline:
                    deadline = now + _WAIT_S
                elif now > deadline:
                    return self._last
                time.sleep(0)  # the writer was preempted in the middle of a write: let it finish

    def _frame(self, values: tuple[float, ...]) -> BoardFrame:
        k = 2 + len(COUNTERS)
        n_in = len(self.input_names)
        counters = {name: int(v) for name, v in zip(COUNTERS, values[2:k], strict=True)}
        inputs = {n: v for n, v in zip(self.input_names, values[k:k + n_in], strict=True) if not math.isnan(v)}
        outputs = dict(zip(self.output_names, values[k + n_in:], strict=True))
        return BoardFrame(int(values[0]), values[1], counters, inputs, outputs)

    def close(self) -> None:
        self._seq_word.release()  # the map cannot close while a view of it exists
        self._map.close()
        with contextlib.suppress(OSError):
            os.close(self.fd)
