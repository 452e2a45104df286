"""Determinism: the same log replayed twice gives byte-identical output logs and CSVs."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from auxhil.replay import replay_log

from .replay_support import scenario, seeded_jitter, write_ecu_log


@pytest.mark.parametrize("out_suffix", [".asc", ".blf", ".log", ".csv"])
def test_two_replays_are_byte_identical(tmp_path: Path, out_suffix: str) -> None:
    h = scenario().config.runtime.frame_s
    log = write_ecu_log(tmp_path / "in.blf", jitter=seeded_jitter(0.5 * h))
    config = scenario().config
    a = replay_log(log, config, out=tmp_path / f"a{out_suffix}", csv_dir=tmp_path / "a")
    replay_log(log, config, out=tmp_path / f"b{out_suffix}", csv_dir=tmp_path / "b")
    assert (tmp_path / f"a{out_suffix}").read_bytes() == (tmp_path / f"b{out_suffix}").read_bytes()
    assert (tmp_path / "a" / "signals.csv").read_bytes() == (tmp_path / "b" / "signals.csv").read_bytes()
    # the output holds the input frames and the simulator's frames, in time order
    frames = list(can.LogReader(str(a.out)))
    assert len(frames) == a.frames + a.counters.sent
    stamps = [m.timestamp for m in frames]
    assert stamps == sorted(stamps)


def test_csv_has_the_simulate_header_and_one_row_per_step(tmp_path: Path) -> None:
    log = write_ecu_log(tmp_path / "in.log")
    res = replay_log(log, scenario().config, csv_dir=tmp_path / "csv", every=10)
    lines = (tmp_path / "csv" / "signals.csv").read_text().splitlines()
    assert lines[0].split(",") == list(res.columns)
    assert lines[0].startswith("time_s,")
    assert len(lines) - 1 == -(-res.steps // 10)
    assert float(lines[2].split(",")[0]) == pytest.approx(10 * scenario().config.runtime.frame_s)
