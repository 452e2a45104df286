"""``auxhil replay`` and ``auxhil validate`` from the command line (in-process)."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from auxhil.cli import main

from ..replay_support import write_ecu_log


def test_replay_one_log_writes_log_and_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = write_ecu_log(tmp_path / "ecu.asc")
    assert main(["replay", str(log), "--out", str(tmp_path / "out.blf"), "--csv", str(tmp_path / "csv")]) == 0
    out = capsys.readouterr().out
    assert "ecu.asc:" in out and "x real time" in out
    assert (tmp_path / "csv" / "signals.csv").read_text().startswith("time_s,")
    assert len(list(can.LogReader(str(tmp_path / "out.blf")))) > 0


def test_replay_folder_in_parallel_one_output_per_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = tmp_path / "logs"
    logs.mkdir()
    write_ecu_log(logs / "a.log")
    write_ecu_log(logs / "b.asc")
    code = main(["replay", str(logs), "--out", str(tmp_path / "out"), "--csv", str(tmp_path / "csv"), "--jobs", "2"])
    assert code == 0, capsys.readouterr()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a-replay.log", "b-replay.asc"]
    a = (tmp_path / "csv" / "a" / "signals.csv").read_bytes()
    b = (tmp_path / "csv" / "b" / "signals.csv").read_bytes()
    assert a == b  # the same traffic in two formats: the same simulation


def test_bad_log_exit_1_names_the_line_and_skip_bad_counts(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    log = write_ecu_log(tmp_path / "ecu.log")
    lines = log.read_text().splitlines(keepends=True)
    lines[50] = "(0.1) can0 1G0#00\n"
    log.write_text("".join(lines))
    assert main(["replay", str(log)]) == 1
    assert "ecu.log:51: expected a readable .log record" in capsys.readouterr().err
    assert main(["replay", str(log), "--skip-bad"]) == 0
    out = capsys.readouterr().out
    assert "skipped 1 bad records" in out and f"skipped: {log}:51:" in out


def test_validate_prints_a_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = write_ecu_log(tmp_path / "ecu.log")
    code = main([
        "validate", str(log), "--csv", str(tmp_path / "v.csv"),
        "--set", "mapping.measured={alt_current_a: {message: ECU_EngineData, signal: EngineSpeed, bus: main, "
                 "factor: 0.01}}",
    ])
    assert code == 0
    out = capsys.readouterr().out
    assert "alt_current_a" in out and "MAE" in out
    assert (tmp_path / "v.csv").read_text().count("\n") == 2
