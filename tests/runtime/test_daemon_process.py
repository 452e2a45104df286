"""The daemon as a process: SIGTERM/SIGINT stop cleanly (exit 0), sd_notify, recording, SIGHUP reload."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

from auxhil.config import load_config
from auxhil.runtime.clock import FakeClock
from auxhil.runtime.daemon import Daemon
from auxhil.runtime.notify import Notifier

from .conftest import write_config
from .procs import ROOT, NotifySocket, auxhil, env


@pytest.fixture
def notify(tmp_path: Path) -> Iterator[NotifySocket]:
    s = NotifySocket(tmp_path / "notify.sock")
    yield s
    s.close()


def _stop(proc: subprocess.Popen[str], sig: int = signal.SIGTERM) -> tuple[int, str]:
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f"the daemon did not stop after {sig!r}:\n{err}")
    return proc.returncode, err


def _read_log(path: Path) -> list[can.Message]:
    with can.LogReader(path) as reader:
        return list(reader)


@pytest.mark.parametrize(("sig", "suffix"), [(signal.SIGTERM, ".asc"), (signal.SIGINT, ".log")])
def test_signal_stops_cleanly_with_summary_notify_and_a_complete_record(
    tmp_path: Path, notify: NotifySocket, sig: int, suffix: str
) -> None:
    record = tmp_path / f"run{suffix}"
    proc = auxhil("run", "--record", str(record), "--quiet", notify=notify.path)
    try:
        assert notify.wait_for("READY=1"), proc.stderr.read() if proc.poll() is not None else "no READY=1"
        assert notify.wait_for("WATCHDOG=1", timeout_s=30)
    finally:
        code, err = _stop(proc, sig)
    assert code == 0, err
    messages = notify.drain()
    assert messages[0].startswith("READY=1") and messages[-1] == "STOPPING=1"
    m = re.search(r"auxhil stopped \(requested\)", err)
    assert m, err
    frames = _read_log(record)
    rx = [f for f in frames if f.is_rx]
    tx = [f for f in frames if not f.is_rx]
    assert rx and tx  # the ECU's commands and the simulator's answers
    ids = {f.arbitration_id for f in tx}
    assert 0x2F0 in ids  # SIM_Status (dbc/auxhil.dbc) is among them: a whole 100 ms cycle ran
    recorded = int(re.search(r"recorded (\d+) frames", err).group(1))  # type: ignore[union-attr]
    assert len(frames) == recorded  # nothing written was lost at the stop


def test_stop_takes_effect_within_one_frame_of_the_request() -> None:
    # behaviour, not timing: the loop notes the tick of the request; the summary says how many began after it
    clock = FakeClock()
    daemon = Daemon(load_config(None, {"bus.channel": "stop-1"}), clock=clock, notifier=Notifier({}))
    plant_step = daemon.plant.step

    def step(inputs: dict[str, float]) -> dict[str, float]:
        if daemon.plant.tick == 100:
            signal.raise_signal(signal.SIGTERM)  # arrives in the middle of a frame
        return plant_step(inputs)

    daemon.plant.step = step  # type: ignore[method-assign]
    result = daemon.run(install_signals=True)
    assert result.stop_reason == "requested"
    assert daemon.loop.frames_after_stop_request is not None
    assert daemon.loop.frames_after_stop_request <= 1
    assert result.stats.frames == 101


def test_sigterm_during_a_flood_with_recording_exits_0_and_the_record_is_readable(
    tmp_path: Path,
) -> None:
    record = tmp_path / "flood.blf"
    proc = subprocess.Popen(
        [sys.executable, str(Path(__file__).with_name("flood_helper.py")), str(record)],
        cwd=ROOT, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    assert proc.stderr is not None
    try:
        # wait for the first status line (= a second of flood)
        lines = 0
        while lines < 1:
            line = proc.stderr.readline()
            assert line, "the helper ended early"
            lines += line.startswith("t=")
    finally:
        code, err = _stop(proc)
    assert code == 0, err
    frames = _read_log(record)
    recorded = int(re.search(r"flood-helper: recorded (\d+) frames", err).group(1))  # type: ignore[union-attr]
    assert len(frames) == recorded
    flood_frames = [f for f in frames if 0x500 <= f.arbitration_id < 0x540]
    assert len(flood_frames) > 1_000  # the flood was being received and recorded when SIGTERM came
    assert any(not f.is_rx for f in frames)


def test_sighup_reloads_a_valid_file_and_refuses_an_invalid_one(tmp_path: Path, notify: NotifySocket) -> None:
    path = write_config(tmp_path / "params.yaml")
    proc = auxhil("run", "--config", str(path), "--quiet", notify=notify.path)
    assert proc.stderr is not None
    try:
        assert notify.wait_for("READY=1")
        write_config(path, {"pump.efficiency": 0.75})
        proc.send_signal(signal.SIGHUP)
        line = ""
        while "reloaded parameters" not in line:
            line = proc.stderr.readline()
            assert line, "the daemon ended"
            assert "reload refused" not in line, line  # a failure, not a wait for a line that never comes
        write_config(path, {"pump.efficiency": 9.0})
        proc.send_signal(signal.SIGHUP)
        while "reload refused" not in line:
            line = proc.stderr.readline()
            assert line, "the daemon ended"
        assert "pump.efficiency" in line
    finally:
        code, err = _stop(proc)
    assert code == 0, err
    assert "reloads 1 (refused 1)" in err


def _file_size_limit(limit: int) -> None:
    import resource  # noqa: PLC0415  (the child's limit, set between fork and exec)

    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def test_a_file_size_limit_ends_the_recording_not_the_daemon_and_the_count_is_the_files(tmp_path: Path) -> None:
    """A write that fails for real (EFBIG under RLIMIT_FSIZE; SIGXFSZ would kill a process that did not ignore it)."""
    record = tmp_path / "limited.asc"
    proc = subprocess.run(
        [sys.executable, "-m", "auxhil", "run", "--duration", "3", "--quiet", "--record", str(record)],
        cwd=ROOT, env=env(), capture_output=True, text=True, timeout=120, check=False,
        preexec_fn=lambda: _file_size_limit(60_000),
    )
    assert proc.returncode == 0, proc.stderr  # the plant ran on to the end
    assert "auxhil stopped (" in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "ERROR" in line]
    assert len(errors) == 1 and "stopped: a write failed" in errors[0], proc.stderr
    m = re.search(r"recorded (\d+) frames \(queued (\d+), dropped 0, write errors 1\)", proc.stderr)
    assert m, proc.stderr
    written, queued = int(m.group(1)), int(m.group(2))
    assert 0 < written < queued
    assert len(_read_log(record)) == written  # the count is what reached the file
    assert record.read_bytes().endswith(b"\n") and record.stat().st_size <= 60_000
