"""One task in this process: its rows, a refused log as an error row, the worker cache."""

from __future__ import annotations

from pathlib import Path

import pytest

from auxhil.batch.tasks import ConfigSpec, Task, TaskOptions, WorkerCache, run_task
from auxhil.config import load_config
from auxhil.validate import validate_log

from .logs import write_measured_log


def test_validate_task_rows_are_the_scores_of_validate_log(tmp_path: Path) -> None:
    log = write_measured_log(tmp_path / "m2.blf", 2, duration_s=0.8)
    config = load_config()
    opts = TaskOptions(signals=("alt_current_a", "battery_voltage_v"))
    cache = WorkerCache()
    out = run_task(Task(0, "validate", str(log), ConfigSpec.of(config), opts), cache)
    direct = validate_log(log, config, signals=list(opts.signals or ()))
    assert [r["signal"] for r in out.rows] == [s.name for s in direct.scores]
    for row, s in zip(out.rows, direct.scores):
        assert row["status"] == "ok" and row["samples"] == s.samples
        assert (row["mae"], row["mre"], row["max_error"]) == (s.mae, s.mre, s.max_error)
    # measured current = simulated + 0.5 A (quantised to 0.01 A)
    assert out.rows[0]["mae"] == pytest.approx(0.5, abs=0.006)
    again = run_task(Task(1, "validate", str(log), ConfigSpec.of(config), opts), cache)
    assert not out.config_cached and again.config_cached and (cache.hits, cache.misses) == (1, 1)


def test_a_refused_log_is_one_error_row(tmp_path: Path) -> None:
    bad = tmp_path / "bad.blf"
    bad.write_bytes(b"not a blf file")
    out = run_task(Task(3, "validate", str(bad), ConfigSpec.of(load_config())))
    assert len(out.rows) == 1
    row = out.rows[0]
    assert row["status"] == "error" and row["log"] == str(bad) and row["signal"] is None
    assert "expected a BLF file header" in row["error"]


def test_cache_keys_follow_the_parameters() -> None:
    config = load_config()
    a = ConfigSpec.of(config).with_point({"pump.vanes": 12})
    assert a.key == ConfigSpec.of(config).with_point({"pump.vanes": 12}).key
    assert a.key != ConfigSpec.of(config).with_point({"pump.vanes": 11}).key
    assert a.build().raw["pump"]["vanes"] == 12


def test_a_kept_plant_gives_the_rows_of_a_fresh_one(tmp_path: Path) -> None:
    """A worker keeps one plant per parameter set; each replay resets it, so a task run after another
    gives exactly the rows it gives on a fresh worker (validate and replay alike)."""
    logs = [write_measured_log(tmp_path / f"m{k}.blf", k, duration_s=0.6) for k in (1, 3)]
    spec = ConfigSpec.of(load_config())
    opts = TaskOptions(signals=("alt_current_a", "battery_voltage_v"))
    for kind in ("validate", "replay"):
        kept = WorkerCache()
        first = run_task(Task(0, kind, str(logs[0]), spec, opts), kept)
        run_task(Task(1, kind, str(logs[1]), spec, opts), kept)
        again = run_task(Task(2, kind, str(logs[0]), spec, opts), kept)
        fresh = run_task(Task(2, kind, str(logs[0]), spec, opts), WorkerCache())
        assert (kept.plant_hits, kept.plant_misses) == (2, 1)
        assert again.rows == fresh.rows == first.rows, kind


def test_a_plant_a_task_changed_is_built_again() -> None:
    config = load_config()
    spec = ConfigSpec.of(config)
    cache = WorkerCache()
    plant = cache.plant(spec, config, "hil")
    assert cache.plant(spec, config, "hil") is plant
    plant.set_belt_fault((0.0, 0.2, 0.0), broken=False)  # a fault a replay's reset does not undo
    other = cache.plant(spec, config, "hil")
    assert other is not plant and not any(other.slip)
    assert cache.plant(spec, config, "mil") is not other  # fidelity is part of the key
