"""The recorder: any python-can format by extension, written by its own thread, complete after close."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import can
import pytest

from auxhil.bus.recorder import Recorder
from auxhil.errors import LogError
from auxhil.logread import LogSource

T0 = 1.7e9  # a Unix time (BLF headers hold calendar times from 1990 on)


def _frames(n: int, t0: float = 1000.0) -> list[can.Message]:
    return [
        can.Message(timestamp=t0 + 0.01 * i, arbitration_id=0x100 + i % 5, is_extended_id=False,
                    data=bytes([i % 256, (3 * i) % 256, 7, 0, 0, 0, 0, i % 16]), channel=0)
        for i in range(n)
    ]


def _until(cond: object, timeout_s: float = 10.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if cond():  # type: ignore[operator]
            return True
        time.sleep(0.005)
    return False


@pytest.mark.parametrize("suffix", [".asc", ".blf", ".log", ".csv", ".trc", ".mf4", ".asc.gz"])
def test_recorded_file_reads_back_complete(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"rec{suffix}"
    frames = _frames(300)
    with Recorder(path) as rec:
        for msg in frames:
            rec.record(msg)
    back = list(can.LogReader(str(path)))
    assert len(back) == len(frames)
    assert [m.arbitration_id for m in back] == [m.arbitration_id for m in frames]
    assert [bytes(m.data) for m in back] == [bytes(m.data) for m in frames]
    dt = [b.timestamp - back[0].timestamp for b in back]
    assert dt == pytest.approx([f.timestamp - frames[0].timestamp for f in frames], abs=1e-3)
    c = rec.counters()
    assert (c.enqueued, c.written, c.dropped, c.write_errors, c.unwritten) == (300, 300, 0, 0, 0)
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # an .mf4's spool is gone


def test_the_loop_only_queues_and_the_writer_commits_within_the_flush_interval(tmp_path: Path) -> None:
    path = tmp_path / "live.log"
    now = [0.0]
    rec = Recorder(path, clock=lambda: now[0], poll_s=0.002)
    try:
        for msg in _frames(10):
            rec.record(msg)
        assert _until(lambda: not rec._queue)  # the writer took them
        time.sleep(0.05)  # several more polls of the writer, still inside the flush interval
        assert path.read_text().count("#") == 0  # buffered, not yet committed
        assert rec.frames == 0
        now[0] = 1.0  # a second on the writer's clock
        assert _until(lambda: path.read_text().count("#") == 10)
        assert _until(lambda: rec.frames == 10)
    finally:
        rec.close()
    rec.close()  # idempotent


def test_a_full_queue_drops_and_counts_and_never_blocks_the_loop(tmp_path: Path) -> None:
    path = tmp_path / "q.log"
    rec = Recorder(path, queue_frames=10, poll_s=30.0)  # the writer sleeps: the queue fills up
    for msg in _frames(25):
        rec.record(msg)
    rec.close()
    c = rec.counters()
    assert (c.enqueued, c.dropped, c.written) == (10, 15, 10)
    assert len(list(can.LogReader(str(path)))) == 10


def test_rotation_by_size_keeps_every_frame(tmp_path: Path) -> None:
    path = tmp_path / "rot.log"
    frames = _frames(2000)
    with Recorder(path, max_bytes=20_000) as rec:
        for msg in frames:
            rec.record(msg)
    files = sorted(tmp_path.glob("rot*.log"))
    assert len(files) > 2
    total = sum(len(list(can.LogReader(str(f)))) for f in files)
    assert total == len(frames) == rec.frames


def test_unwritable_path_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(LogError, match="expected a writable log file"):
        Recorder(tmp_path / "file" / "sub" / "rec.asc")


def test_unknown_format_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(LogError, match="expected a writable log file"):
        Recorder(tmp_path / "rec.xyz")


def test_mf4_with_a_size_limit_is_refused_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(LogError, match=r"expected a format other than \.mf4 with a size limit"):
        Recorder(tmp_path / "rec.mf4", max_bytes=10_000)


def test_a_committed_blf_is_readable_while_recording_goes_on_with_its_start_time(tmp_path: Path) -> None:
    """After a commit the frames so far are in complete containers, the header carries the start time."""
    path = tmp_path / "live.blf"
    frames = _frames(50, T0)
    rec = Recorder(path)
    try:
        for msg in frames:
            rec.record(msg)
        assert rec.sync()
        back = list(LogSource(path))
        assert len(back) == 50
        assert [m.timestamp for m in back] == pytest.approx([m.timestamp for m in frames], abs=1e-3)
    finally:
        rec.close()
    assert len(list(can.LogReader(str(path)))) == 50


def _fifo_allowed() -> bool:
    result: list[bool] = []

    def probe() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            result.append(True)
        except (OSError, AttributeError):
            result.append(False)

    t = threading.Thread(target=probe)
    t.start()
    t.join()
    return result[0]


@pytest.mark.skipif(not _fifo_allowed(), reason="SCHED_FIFO needs CAP_SYS_NICE")
def test_the_writer_runs_at_the_loops_priority(tmp_path: Path) -> None:
    with Recorder(tmp_path / "p.log", priority=7) as rec:
        rec.record(_frames(1)[0])
        assert rec.sync()
        tid = rec.native_id
        assert tid is not None
        assert os.sched_getscheduler(tid) == os.SCHED_FIFO
        assert os.sched_getparam(tid).sched_priority == 7
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the caller's own policy is untouched


def test_a_kick_lets_the_writer_write_in_the_slack_and_a_late_writer_waits_for_the_next(tmp_path: Path) -> None:
    """The daemon kicks the writer right before the loop sleeps; past the slack the writer leaves the GIL alone."""
    rec = Recorder(tmp_path / "k.log", poll_s=30.0, slack_s=0.0)  # no polling: only kicks wake the writer
    try:
        for msg in _frames(10):
            rec.record(msg)
        rec.kick()  # a slack of 0: over before the writer wakes
        time.sleep(0.2)
        assert len(rec._queue) == 10
        rec.slack_s = 5.0
        rec.kick()
        assert _until(lambda: not rec._queue)
    finally:
        rec.close()
    assert rec.frames == 10
