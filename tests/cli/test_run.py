"""``auxhil run``: the default demo, recording, status line, refused input (exit 1)."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from auxhil.cli import main


def test_default_run_serves_the_builtin_ecu_and_records_both_directions(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    record = tmp_path / "demo.asc"
    assert main(["run", "--duration", "0.6", "--quiet", "--record", str(record)]) == 0
    err = capsys.readouterr().err
    assert "auxhil stopped (requested)" in err
    with can.LogReader(record) as reader:
        frames = list(reader)
    assert any(f.is_rx for f in frames) and any(not f.is_rx for f in frames)


def test_live_status_line_every_second(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--duration", "1.2"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("t=")]
    assert len(lines) == 1
    for word in ("eng", "ac", "alt", "pump", "frame", "ovr", "rx", "tx"):
        assert word in lines[0]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--duration", "-1"], "--duration: expected a number of seconds > 0"),
        (["--interface", "no_such_interface"], "bus.main: expected to open python-can interface 'no_such_interface'"),
        (["--set", "runtime.overrun_policy=sometimes"], "runtime.overrun_policy: expected one of 'skip', 'stop'"),
        (["--set", "bus.drain_max_frames=0"], "bus.drain_max_frames: expected a number in [1, 100000]"),
        (["--no-ecu", "--scenario", "x.yaml"], "--scenario: expected no --no-ecu"),
    ],
)
def test_refused_input_exits_1_with_one_message(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", "--quiet", *argv]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ")
    assert message in err
    assert "Traceback" not in err
