"""MF4 through a BLF spool: the conversion python-can and asammdf read back, and a kill -9 that loses ~1 s."""

from __future__ import annotations

import errno
import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pytest
from asammdf import MDF

from auxhil.bus import mf4spool

from .helpers import ROOT, daemon_env, record_command, record_then_kill_9

T0 = 1.7e9


def _mixed(n: int) -> list[can.Message]:
    """Data frames (standard and extended ids, received and sent) with every 10th a remote frame."""
    out = []
    for i in range(n):
        t = T0 + 0.001 * i
        if i % 10 == 9:
            out.append(can.Message(timestamp=t, arbitration_id=0x11, is_remote_frame=True, dlc=2, channel=0))
        else:
            out.append(can.Message(timestamp=t, arbitration_id=(0x18FF0000 + i % 3) if i % 4 == 0 else 0x100 + i % 7,
                                   is_extended_id=i % 4 == 0, is_rx=i % 2 == 0,
                                   data=bytes([i % 256, i // 256 % 256, 3, 4][: 1 + i % 4]), channel=0))
    return out


def _same(back: list[can.Message], frames: list[can.Message]) -> None:
    assert len(back) == len(frames)
    key = [(m.timestamp, m.arbitration_id) for m in back]
    back = [m for _, m in sorted(zip(key, back, strict=True), key=lambda p: p[0])]  # groups are read one by one
    assert [m.arbitration_id for m in back] == [m.arbitration_id for m in frames]
    assert [m.is_extended_id for m in back] == [m.is_extended_id for m in frames]
    assert [m.is_remote_frame for m in back] == [m.is_remote_frame for m in frames]
    assert [m.is_rx for m in back] == [m.is_rx for m in frames]
    assert [bytes(m.data) for m in back if not m.is_remote_frame] == [
        bytes(m.data) for m in frames if not m.is_remote_frame
    ]
    np.testing.assert_allclose([m.timestamp for m in back], [m.timestamp for m in frames], rtol=0, atol=1e-6)


def test_a_converted_spool_reads_back_in_python_can_and_asammdf(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(mf4spool, "CHUNK_FRAMES", 37)  # several chunks of each kind
    frames = _mixed(500)
    spool = tmp_path / "x.mf4.spool.blf"
    with can.BLFWriter(str(spool)) as w:
        for m in frames:
            w.on_message_received(m)
    target = tmp_path / "x.mf4"
    assert mf4spool.convert(spool, target) == 500
    _same(list(can.LogReader(str(target))), frames)
    with MDF(str(target)) as mdf:
        ids = mdf.get("CAN_DataFrame.ID", group=0).samples
        assert len(ids) == 450
        assert len(mdf.get("CAN_RemoteFrame.ID", group=2).samples) == 50
        assert mdf.header.start_time.timestamp() == pytest.approx(T0, abs=1e-6)  # the first frame's time


def test_an_empty_spool_gives_an_empty_mf4(tmp_path: Path) -> None:
    spool = tmp_path / "e.mf4.spool.blf"
    can.BLFWriter(str(spool)).stop()
    assert mf4spool.convert(spool, tmp_path / "e.mf4") == 0
    assert list(can.LogReader(str(tmp_path / "e.mf4"))) == []


def test_a_leftover_spool_is_recovered_beside_the_target_without_overwriting(tmp_path: Path) -> None:
    target = tmp_path / "run.mf4"
    for expected in ("run.recovered.mf4", "run.recovered-2.mf4"):
        with can.BLFWriter(str(mf4spool.spool_path(target))) as w:
            for m in _mixed(30):
                w.on_message_received(m)
        out = mf4spool.recover_leftover(target)
        assert out is not None and out.name == expected
        assert len(list(can.LogReader(str(out)))) == 30
        assert not mf4spool.spool_path(target).exists()
    assert mf4spool.recover_leftover(target) is None


def test_kill_9_while_recording_mf4_loses_about_a_second_and_the_next_start_recovers_it(tmp_path: Path) -> None:
    target = tmp_path / "run.mf4"
    spool = mf4spool.spool_path(target)
    killed_at = record_then_kill_9(target, spool, 144)  # the BLF header alone is 144 bytes
    assert not target.exists()  # python-can's MF4Writer would have left 0 bytes; the spool is the recording
    frames = list(can.LogReader(str(spool)))  # a plain BLF file, readable as it was left
    assert len(frames) > 500
    assert frames[0].timestamp > killed_at - 60  # absolute times: the header was rewritten at each commit
    lost_s = killed_at - frames[-1].timestamp
    assert lost_s < 2.5, f"{lost_s:.2f} s lost"  # commits every second (plus the writer's poll and a loaded machine)
    # the next recording to the same file converts the leftover first
    again = subprocess.run([*record_command(target), "--duration", "0.5"], cwd=ROOT, env=daemon_env(),
                           capture_output=True, text=True,
                           timeout=120, check=False)
    assert again.returncode == 0, again.stderr
    recovered = tmp_path / "run.recovered.mf4"
    assert f"{len(frames)} frames recovered to {recovered}" in again.stderr
    back = list(can.LogReader(str(recovered)))
    assert len(back) == len(frames)
    with MDF(str(recovered)) as mdf:
        n = len(mdf.get("CAN_DataFrame.ID", group=0).samples) + len(mdf.get("CAN_RemoteFrame.ID", group=2).samples)
    assert n == len(frames)
    assert len(list(can.LogReader(str(target)))) > 0  # and the new recording is complete
    assert not spool.exists()


def test_a_conversion_whose_frames_fail_midway_leaves_no_mf4_file(tmp_path: Path) -> None:
    target = tmp_path / "cut.mf4"

    def frames() -> object:
        yield from _mixed(500)
        raise OSError(5, "Input/output error")  # the spool cannot be read further

    with pytest.raises(OSError, match="Input/output error"):
        mf4spool.write_mf4(frames(), target)  # type: ignore[arg-type]
    assert not target.exists()


#: writes 3000 frames with write_mf4 under a file size limit of argv[2] bytes (SIGXFSZ ignored: EFBIG)
_LIMITED_WRITE = r"""
import resource, signal, sys
from pathlib import Path
import can
from auxhil.bus import mf4spool
target, limit = Path(sys.argv[1]), int(sys.argv[2])
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
frames = (can.Message(timestamp=1.7e9 + 0.001 * k, arbitration_id=0x100 + k % 7, data=bytes([k % 256] * 8))
          for k in range(3000))
try:
    mf4spool.write_mf4(frames, target)
except OSError as err:
    print("failed", err.errno)
else:
    print("written")
"""


def test_a_conversion_that_overruns_the_disk_leaves_no_half_written_mf4_file(tmp_path: Path) -> None:
    target = tmp_path / "full.mf4"
    proc = subprocess.run([sys.executable, "-c", _LIMITED_WRITE, str(target), "4000"],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["failed", str(errno.EFBIG)]  # 3000 frames do not fit in 4000 bytes
    assert not target.exists()
