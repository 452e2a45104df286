"""Bad logs: a clear error naming file and line (or byte), or with skip_bad the rest replayed and counted."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from auxhil.errors import LogError
from auxhil.logread import LogSource
from auxhil.replay import replay_log

from .replay_support import scenario, write_ecu_log


def _corrupt_line(path: Path, index: int) -> int:
    """Make the last data byte of the ``index``-th data-frame line of a text log not hex; return its line number."""
    lines = path.read_text().splitlines(keepends=True)
    # data frames only: a LIN header (remote frame, ASC " r ", candump "#R") has no data byte to corrupt
    frame_lines = [i for i, line in enumerate(lines)
                   if ("#" in line and "#R" not in line) or (" Rx " in line and " d " in line)]
    i = frame_lines[index]
    text = lines[i].rstrip("\n")
    if "#" in text:  # candump: (ts) can0 123#11223344 -> ...#112233zz
        lines[i] = text[:-2] + "zz\n"
    else:  # ASC: ... Rx d 8 01 02 ... -> the last byte zz
        head, _, _last = text.rpartition(" ")
        lines[i] = head + " zz\n"
    path.write_text("".join(lines))
    return i + 1


@pytest.mark.parametrize("suffix", [".log", ".asc"])
def test_corrupted_text_line_is_named(tmp_path: Path, suffix: str) -> None:
    log = write_ecu_log(tmp_path / f"bad{suffix}")
    line = _corrupt_line(log, 100)
    with pytest.raises(LogError, match=rf"bad\{suffix}:{line}: expected a readable \{suffix} record"):
        replay_log(log, scenario().config)


@pytest.mark.parametrize("suffix", [".log", ".asc"])
def test_skip_bad_replays_the_rest_and_counts(tmp_path: Path, suffix: str) -> None:
    log = write_ecu_log(tmp_path / f"bad{suffix}")
    total = len(list(can.LogReader(str(log))))
    line_a = _corrupt_line(log, 100)
    line_b = _corrupt_line(log, 300)
    res = replay_log(log, scenario().config, skip_bad=True)
    assert res.skipped == 2
    assert res.frames == total - 2  # every other frame, also after the bad lines
    assert [i.split(": ")[0] for i in res.issues] == [f"{log}:{line_a}", f"{log}:{line_b}"]


def test_error_keeps_what_was_already_written(tmp_path: Path) -> None:
    log = write_ecu_log(tmp_path / "bad.log")
    _corrupt_line(log, 200)
    out = tmp_path / "out.blf"
    with pytest.raises(LogError):
        replay_log(log, scenario().config, out=out, csv_dir=tmp_path / "csv")
    written = list(can.LogReader(str(out)))  # closed properly: a complete, readable file
    assert len(written) > 200
    assert len((tmp_path / "csv" / "signals.csv").read_text().splitlines()) > 100


def test_truncated_blf_is_named_with_its_byte_offset(tmp_path: Path) -> None:
    log = write_ecu_log(tmp_path / "full.blf")
    data = log.read_bytes()
    cut = tmp_path / "cut.blf"
    cut.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(LogError, match=r"cut\.blf: byte \d+: expected a readable \.blf record, but got truncated"):
        replay_log(cut, scenario().config)
    src = LogSource(cut, skip_bad=True)
    frames = list(src)
    assert src.skipped == 1
    assert 0 < len(frames) < len(list(can.LogReader(str(log))))


def test_corrupted_blf_container_costs_only_its_own_frames(tmp_path: Path) -> None:
    frames = [can.Message(timestamp=0.001 * i, arbitration_id=0x123, is_extended_id=False, data=bytes([i % 256] * 8))
              for i in range(3000)]
    path = tmp_path / "small.blf"
    with can.BLFWriter(str(path), max_container_size=4096) as w:
        for msg in frames:
            w.on_message_received(msg)
    data = bytearray(path.read_bytes())
    first = data.find(b"LOBJ")
    middle = data.find(b"LOBJ", len(data) // 2)
    data[middle + 40 : middle + 80] = b"\xff" * 40  # inside one compressed container
    path.write_bytes(bytes(data))
    assert first > 0
    with pytest.raises(LogError, match=r"small\.blf: byte \d+"):
        list(LogSource(path))
    src = LogSource(path, skip_bad=True)
    got = list(src)
    assert src.skipped == 1  # one bad region (its errors in the straddling objects after it are one loss)
    assert len(frames) - 400 < len(got) < len(frames)  # about one container (~ 4 kB, ~ 300 frames) lost
    assert got[-1].data == frames[-1].data  # reading went on after it


def test_missing_log_and_unknown_format_are_clear(tmp_path: Path) -> None:
    with pytest.raises(LogError, match="does not exist"):
        replay_log(tmp_path / "none.asc", scenario().config)
    odd = tmp_path / "x.xyz"
    odd.write_text("hello")
    with pytest.raises(LogError, match="expected a log format python-can reads"):
        replay_log(odd, scenario().config)


def _dlc15_asc(path: Path) -> Path:
    path.write_text(
        "date Wed Dec 16 09:00:00.000 am 2026\nbase hex  timestamps absolute\ninternal events logged\n"
        "Begin Triggerblock Wed Dec 16 09:00:00.000 am 2026\n"
        "   0.001000 1  100             Rx   d 8 01 02 03 04 05 06 07 08\n"
        "   0.002000 1  100             Rx   d f 01 02 03 04 05 06 07 08\n"
        "   0.003000 1  100             Rx   d 8 01 02 03 04 05 06 07 08\n"
        "End TriggerBlock\n"
    )
    return path


def _dlc15_blf(path: Path) -> Path:
    with can.BLFWriter(str(path)) as w:
        for i, dlc in enumerate((8, 15, 8)):
            w.on_message_received(can.Message(timestamp=1.7e9 + 0.001 * i, arbitration_id=0x100, dlc=dlc,
                                              data=bytes(range(1, 9)), is_extended_id=False, check=False))
    return path


@pytest.mark.parametrize("make", [_dlc15_asc, _dlc15_blf])
def test_a_classic_frame_with_a_dlc_above_8_is_read_and_then_refused_by_the_codec(tmp_path: Path, make: object) -> None:
    """DLC 9-15 on a classic frame is in real logs (Vector's: 8 data bytes): the log is read, the codec counts it."""
    log = make(tmp_path / ("dlc.asc" if make is _dlc15_asc else "dlc.blf"))  # type: ignore[operator]
    assert [m.dlc > 8 for m in LogSource(log)] == [False, True, False]
    res = replay_log(log, scenario().config)
    assert res.frames == 3
    assert res.counters.wrong_length == 1  # the DLC 15 frame (python-can's ASC reader makes hex f 64)


def test_a_7_byte_blf_says_how_short_it_is(tmp_path: Path) -> None:
    log = tmp_path / "seven.blf"
    log.write_bytes(b"LOGG\x90\x00\x00")
    with pytest.raises(LogError) as err:
        list(LogSource(log))
    assert str(err.value) == f"{log}: byte 7: expected a BLF file header of 144 bytes, but got a file of 7 bytes"
