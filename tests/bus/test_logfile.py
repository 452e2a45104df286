"""A write that fails for real (a file size limit: EFBIG) ends the recording at its last complete record.

Each case runs a recorder in a child process under ``RLIMIT_FSIZE`` with
SIGXFSZ ignored, so that the write that crosses the limit fails with EFBIG
(what a full disk does with ENOSPC), after part of it reached the file.
"""

from __future__ import annotations

import datetime
import gzip
import json
import subprocess
import sys
from pathlib import Path

import can
import pytest

from .helpers import record_then_kill_9

CHILD = r"""
import json, logging, resource, signal, sys
import can
from auxhil.bus.recorder import Recorder

path, limit = sys.argv[1], int(sys.argv[2])
logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s", stream=sys.stderr)
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
rec = Recorder(path, flush_interval_s=0.0, poll_s=0.001)
t0 = 1.7e9
for batch in range(60):  # 60 batches of 50 frames, each committed: the limit falls inside one of them
    for i in range(50):
        k = 50 * batch + i
        rec.record(can.Message(timestamp=t0 + 0.001 * k, arbitration_id=0x100 + k % 7,
                               data=bytes([k % 256, k // 256 % 256, 1, 2, 3, 4, 5, 6]), channel=0))
    rec.sync()
rec.close()
print(json.dumps(rec.counters().as_dict()))
"""

#: file size limit, bytes: text logs take ~40 bytes a frame, compressed BLF containers ~10
LIMITS = {".blf": 10_000, ".mf4": 10_000}
LIMIT = 40_000


def _record_under_a_size_limit(path: Path) -> tuple[dict[str, int], str]:
    limit = LIMITS.get(path.suffix, LIMIT)
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, str(path), str(limit)], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1]), proc.stderr


@pytest.mark.parametrize("suffix", [".asc", ".csv", ".trc", ".log", ".blf"])
def test_a_failed_write_leaves_a_readable_file_and_an_exact_count(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"full{suffix}"
    counters, stderr = _record_under_a_size_limit(path)
    size = path.stat().st_size
    assert 0 < size <= LIMITS.get(suffix, LIMIT)
    assert counters["write_errors"] == 1
    assert counters["enqueued"] == 3000 and counters["dropped"] == 0
    assert 0 < counters["written"] < 3000
    assert counters["written"] + counters["unwritten"] == 3000
    assert counters["written"] % 50 == 0  # cut back to the last commit, whole batches
    back = list(can.LogReader(str(path)))
    assert len(back) == counters["written"]  # the count is what the file holds
    assert [m.data[0] | m.data[1] << 8 for m in back] == list(range(counters["written"]))
    if suffix != ".blf":
        assert path.read_bytes().endswith(b"\n")  # no half-written line
    errors = [line for line in stderr.splitlines() if line.startswith("ERROR")]
    assert len(errors) == 1, stderr
    assert "stopped: a write failed" in errors[0] and "File too large" in errors[0]
    assert f"the file holds the first {counters['written']} frames" in errors[0]


def test_an_mf4_recording_keeps_what_its_spool_holds_when_a_write_fails(tmp_path: Path) -> None:
    path = tmp_path / "full.mf4"
    counters, _ = _record_under_a_size_limit(path)
    assert counters["write_errors"] == 1 and 0 < counters["written"] < 3000
    if path.exists():  # the MF4 file fitted under the limit: converted from the spool, which is gone
        assert len(list(can.LogReader(str(path)))) == counters["written"]
    else:  # the conversion crossed the limit too: the spool (a BLF file) is kept for the next start
        spool = tmp_path / "full.mf4.spool.blf"
        assert len(list(can.LogReader(str(spool)))) == counters["written"]


def test_a_gzip_log_is_whole_members_readable_at_every_commit(tmp_path: Path) -> None:
    from auxhil.bus.logfile import LogFile  # noqa: PLC0415 - as the other tests of this module, beside its use

    path = tmp_path / "run.asc.gz"
    log = LogFile(path)
    for i in range(90):
        log.write(can.Message(timestamp=1000.0 + i, arbitration_id=0x100 + i, data=bytes([i]) * 8))
        if i % 30 == 29:
            log.commit()
            # what a kill -9 would leave now: complete members, no cut-off stream
            assert len(list(can.LogReader(str(path)))) == i + 1
            assert subprocess.run(["gzip", "-t", str(path)], check=False).returncode == 0
    log.close()
    frames = list(can.LogReader(str(path)))
    assert [f.arbitration_id for f in frames] == [0x100 + i for i in range(90)]
    assert gzip.decompress(path.read_bytes()).decode().rstrip().endswith("End TriggerBlock")


def test_kill_9_while_recording_asc_gz_leaves_a_file_zcat_reads_to_about_a_second_before(tmp_path: Path) -> None:
    target = tmp_path / "run.asc.gz"
    killed_at = record_then_kill_9(target, target, 199)  # until the first commit with frames
    zcat = subprocess.run(["gzip", "-dc", str(target)], capture_output=True, check=False)
    assert zcat.returncode == 0, zcat.stderr  # no "unexpected end of file": every member is whole
    frames = list(can.LogReader(str(target)))  # times relative to the trigger block's start
    assert len(frames) > 500
    begin = next(line for line in zcat.stdout.decode().splitlines() if line.startswith("Begin Triggerblock "))
    started = datetime.datetime.strptime(begin.removeprefix("Begin Triggerblock "), "%a %b %d %H:%M:%S.%f %Y")
    lost_s = killed_at - (started.timestamp() + frames[-1].timestamp)
    assert lost_s < 2.5, f"{lost_s:.2f} s lost"  # a member per commit, every second (plus a loaded machine)
