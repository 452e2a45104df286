"""The frame board: one consistent frame per read, across two processes."""

from __future__ import annotations

import json
import math
import os
import struct
import subprocess
import sys
import time

from auxhil.control.board import COUNTERS, FrameBoard

INPUTS = ("engine_speed_rpm", "electrical_load_w", "ac_duty")
OUTPUTS = ("time_s", "alt_current_a", "battery_voltage_v", "pump_pressure_bar")

#: a reader process: reads the board as fast as it can until it saw 200 different frames (or SECONDS
#: passed), and counts the copies whose values do not all belong to one tick (a torn copy)
READER = r"""
import json, sys, time
from auxhil.control.board import FrameBoard
fd, seconds = int(sys.argv[1]), float(sys.argv[2])
board = FrameBoard(fd, sys.argv[3].split(","), sys.argv[4].split(","))
reads = torn = 0
ticks = set()
print("ready", flush=True)
end = time.monotonic() + seconds
while len(ticks) < 200 and time.monotonic() < end:
    f = board.read()
    if f is None:
        continue
    reads += 1
    ticks.add(f.tick)
    values = [f.time_s, *f.counters.values(), *f.inputs.values(), *f.outputs.values()]
    torn += any(v != f.tick for v in values)
print(json.dumps({"reads": reads, "torn": torn, "ticks": len(ticks)}))
"""


#: a reader process: after the first frame, reads the board as fast as it can for SECONDS and counts the
#: reads that found nothing published (a frame was, so each such read lost it)
RACER = r"""
import json, sys, time
from auxhil.control.board import FrameBoard
fd, seconds = int(sys.argv[1]), float(sys.argv[2])
board = FrameBoard(fd, sys.argv[3].split(","), sys.argv[4].split(","))
print("ready", flush=True)
while board.read() is None:
    pass
reads = lost = 0
end = time.monotonic() + seconds
while time.monotonic() < end:
    for _ in range(100):
        lost += board.read() is None
    reads += 100
print(json.dumps({"reads": reads, "lost": lost}))
"""


def test_nothing_is_read_before_the_first_frame_and_an_unnamed_input_is_left_out() -> None:
    board = FrameBoard.create(INPUTS, OUTPUTS)
    try:
        assert board.read() is None
        board.publish(7, 0.0112, range(len(COUNTERS)), {"engine_speed_rpm": 800.0, "ac_duty": 0.5},
                      {"time_s": 0.0112, "alt_current_a": 12.5, "battery_voltage_v": 14.1, "pump_pressure_bar": 3.0})
        f = board.read()
        assert f is not None
        assert (f.tick, f.time_s) == (7, 0.0112)
        assert f.inputs == {"engine_speed_rpm": 800.0, "ac_duty": 0.5}  # electrical_load_w: not in this frame
        assert f.outputs["alt_current_a"] == 12.5 and math.isfinite(f.outputs["battery_voltage_v"])
        assert f.counters == dict(zip(COUNTERS, range(len(COUNTERS)), strict=True))
    finally:
        board.close()


def test_an_input_the_frame_does_not_carry_reads_the_plants_default() -> None:
    board = FrameBoard.create(INPUTS, OUTPUTS, {"electrical_load_w": 350.0})  # the value the plant stepped with
    try:
        board.publish(3, 0.0048, range(len(COUNTERS)), {"engine_speed_rpm": 800.0, "ac_duty": 0.5},
                      {"time_s": 0.0048, "alt_current_a": 12.5, "battery_voltage_v": 14.1, "pump_pressure_bar": 3.0})
        f = board.read()
        assert f is not None
        assert f.inputs == {"engine_speed_rpm": 800.0, "ac_duty": 0.5, "electrical_load_w": 350.0}
    finally:
        board.close()


def _race(script: str, seconds: float) -> tuple[dict, int]:
    """Run reader ``script`` in another process while this one publishes frame after frame (every value of
    frame N is N) until the reader ends; its JSON result and the number of frames published."""
    board = FrameBoard.create(INPUTS, OUTPUTS)
    try:
        reader = subprocess.Popen(
            [sys.executable, "-c", script, str(board.fd), str(seconds), ",".join(INPUTS), ",".join(OUTPUTS)],
            pass_fds=(board.fd,), stdout=subprocess.PIPE, text=True)
        assert reader.stdout is not None
        assert reader.stdout.readline() == "ready\n"
        counters = [0] * len(COUNTERS)
        tick = 0
        end = time.monotonic() + 60.0
        while reader.poll() is None and time.monotonic() < end:
            tick += 1
            counters[:] = [tick] * len(COUNTERS)
            board.publish(tick, float(tick), counters, dict.fromkeys(INPUTS, float(tick)),
                          dict.fromkeys(OUTPUTS, float(tick)))
        return json.loads(reader.communicate(timeout=30)[0]), tick  # what followed 'ready'
    finally:
        board.close()


def test_a_reader_in_another_process_never_sees_a_torn_frame() -> None:
    result, _ = _race(READER, 30.0)
    assert result["ticks"] == 200 and result["reads"] >= 200  # it read while the frames changed under it
    assert result["torn"] == 0


def test_a_writer_stopped_in_the_middle_of_a_write_leaves_the_reader_its_last_frame() -> None:
    # the writer's first half of a write (the sequence odd, part of the record new), then nothing: a
    # daemon whose vCPU the host stopped there, as seen by the server's process
    board = FrameBoard.create(INPUTS, OUTPUTS)
    fresh = FrameBoard(os.dup(board.fd), INPUTS, OUTPUTS)  # a reader that has read nothing yet
    try:
        board.publish(5, 0.008, range(len(COUNTERS)), dict.fromkeys(INPUTS, 5.0), dict.fromkeys(OUTPUTS, 5.0))
        first = board.read()
        assert first is not None and first.tick == 5
        seq = board._seq
        mapped = board._map
        mapped[:8] = (seq + 1).to_bytes(8, "little")  # odd: a write in progress
        struct.pack_into("<2d", mapped, 8, 6.0, 0.0096)  # the new record begun: its tick and time, no more
        t0 = time.monotonic()
        again = board.read()
        waited = time.monotonic() - t0
        assert again == first  # the last consistent frame, not a torn one, and no exception
        assert fresh.read() is None  # it has no consistent frame to give
        assert waited < 0.5  # it does not spin on the server's event loop for as long as the writer is stopped
        board.publish(6, 0.0096, range(len(COUNTERS)), dict.fromkeys(INPUTS, 6.0), dict.fromkeys(OUTPUTS, 6.0))
        latest = fresh.read()
        assert latest is not None and latest.tick == 6 and latest.outputs["alt_current_a"] == 6.0
    finally:
        fresh.close()
        board.close()


def test_a_reader_racing_the_writer_never_reads_nothing_published_once_a_frame_was() -> None:
    # struct.pack_into zeroes the bytes it packs before it writes them: a sequence number written with it
    # read as 0 ("nothing published") in about one read in 120 here, against a writer publishing 190 000
    # frames a second (at the daemon's 625 a second, of the order of one read in 30 000: a GET /signals
    # answered with no frame)
    result, frames = _race(RACER, 3.0)
    assert result["reads"] > 10_000 and frames > 10_000  # both sides ran, side by side
    assert result["lost"] == 0
