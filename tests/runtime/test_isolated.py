"""The reload's check in a child process: the checked parameters come back; refusals, memory and time limits."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import pytest

from auxhil.config import load_config
from auxhil.errors import ConfigError
from auxhil.runtime.isolated import load_config_isolated

from .conftest import write_config


def test_the_checked_parameters_come_back_equal_to_a_check_in_process(tmp_path: Path) -> None:
    path = write_config(tmp_path / "p.yaml", {"pump.efficiency": 0.7})
    here = load_config(path)
    there = load_config_isolated(path, {"pump.vanes": 12})
    assert there.raw["pump"]["efficiency"] == 0.7 and there.raw["pump"]["vanes"] == 12
    assert there.sections["belt"] == here.sections["belt"]
    assert pickle.loads(pickle.dumps(here)).sections == here.sections


def test_a_refusal_is_one_config_error_line(tmp_path: Path) -> None:
    path = write_config(tmp_path / "p.yaml", {"pump.efficiency": 7.0})
    with pytest.raises(ConfigError, match=r"pump\.efficiency: expected a number in"):
        load_config_isolated(path, {})


def test_the_memory_limit_turns_an_exhausting_file_into_a_refusal(tmp_path: Path) -> None:
    path = write_config(tmp_path / "p.yaml")
    # 16 MiB of address space, less than the child uses already (~30 MiB): its next allocations fail, one refusal
    with pytest.raises(ConfigError, match="expected"):
        load_config_isolated(path, {}, memory_bytes=16 * 1024**2)


def test_the_time_limit_stops_the_check(tmp_path: Path) -> None:
    fifo = tmp_path / "never.yaml"
    os.mkfifo(fifo)  # opening it for reading waits for a writer that never comes
    with pytest.raises(ConfigError, match=r"expected the check to end within 3 s"):
        load_config_isolated(fifo, {}, timeout_s=3.0)
