"""What ``replay --out`` writes: the input's start date (ASC, .asc.gz too), directions, one channel."""

from __future__ import annotations

import gzip
from datetime import datetime
from pathlib import Path

import can
import numpy as np
import pytest

from auxhil.config import load_config
from auxhil.replay import _CSV_CHUNK, _CsvStream, replay_log

LOGS = "can-logs"


def _date_line(path: Path) -> str:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", encoding="utf-8") as fh:  # type: ignore[operator]
        return str(fh.readline()).strip()


@pytest.mark.parametrize(("name", "out_name"), [("logfile.asc", "o.asc"), ("test_CanMessage.asc.gz", "o.asc.gz")])
def test_asc_output_keeps_the_input_start_date_byte_for_byte(shared_reference: Path, tmp_path: Path,
                                                             name: str, out_name: str) -> None:
    src = shared_reference / LOGS / name
    config = load_config()
    a = replay_log(src, config, out=tmp_path / "a" / out_name).out
    b = replay_log(src, config, out=tmp_path / "b" / out_name).out
    assert a is not None and b is not None
    # the same instant (the input spells it in German: "Sam Sep 30 15:06:13.191 2017"): not 1970, not the wall clock
    start = datetime(2017, 9, 30, 15, 6, 13, 191000).timestamp()
    written = _date_line(a).split(maxsplit=2)[2]  # without "date" and the weekday, as python-can parses it
    assert can.ASCReader._datetime_to_timestamp(written) == pytest.approx(start, abs=1e-3)
    assert a.read_bytes() == b.read_bytes()  # reproducible, the gzip header included
    with can.LogReader(a) as reader:
        assert len(list(reader)) > 0


def test_simulator_frames_are_tx_and_log_frames_keep_their_direction(shared_reference: Path, tmp_path: Path) -> None:
    src = shared_reference / LOGS / "logfile.asc"
    with can.LogReader(src) as reader:
        given = [(m.arbitration_id, m.is_rx) for m in reader if not m.is_error_frame]
    out = replay_log(src, load_config(), out=tmp_path / "o.log").out
    assert out is not None
    with can.LogReader(out) as reader:
        frames = [m for m in reader if not m.is_error_frame]
    sim_ids = {0x200, 0x201, 0x202, 0x210, 0x211, 0x220, 0x230, 0x2F0, 0x2F1, 0x11}
    sim = [m for m in frames if m.arbitration_id in sim_ids and not m.is_extended_id]
    assert sim and all(not m.is_rx for m in sim)  # what the simulator sends is Tx, as `run --record` writes it
    inputs = [(m.arbitration_id, m.is_rx) for m in frames if m not in sim]
    assert sorted(inputs) == sorted((i, rx) for i, rx in given if i not in sim_ids)
    assert {m.channel for m in sim} <= {m.channel for m in frames if m not in sim}  # on the log's bus


def test_the_signals_csv_is_written_as_numpy_savetxt_writes_it(tmp_path: Path) -> None:
    """The replay writes its CSV without numpy, in simulate's format: ``numpy.savetxt(fmt="%.9g")``."""
    rng = np.random.default_rng(7)
    rows = rng.normal(size=(_CSV_CHUNK + 5, 4)) * 10.0 ** rng.integers(-12, 12, size=(_CSV_CHUNK + 5, 4))
    rows[0] = [0.0, -0.0, 1e308, 5e-324]
    rows[1] = [1.0, 12345678901.0, -1.5, 0.1]
    stream = _CsvStream(tmp_path / "signals.csv", ("a", "b", "c", "d"))
    for row in rows.tolist():
        stream.add(row)
    stream.add([True, 3, 2.5, -7])  # bools and ints are written as floats, as numpy's array makes them
    stream.close()
    with (tmp_path / "ref.csv").open("w", encoding="utf-8", newline="\n") as fh:
        fh.write("a,b,c,d\n")
        np.savetxt(fh, np.vstack([rows, [[1.0, 3.0, 2.5, -7.0]]]), delimiter=",", fmt="%.9g")
    assert (tmp_path / "signals.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()
