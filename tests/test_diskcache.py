"""Values stored between processes: given back equal, or not at all."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

from auxhil import diskcache


@pytest.fixture(autouse=True)
def _cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_a_stored_value_comes_back_equal_to_the_last_bit() -> None:
    value = {"dh": 110747.2878144909, "tiny": 5e-324, "rows": [[0.1, 0.2], [1.0 / 3.0]]}
    assert diskcache.load("thing", "k1") is None
    diskcache.save("thing", "k1", value)
    assert diskcache.load("thing", "k1") == value
    assert diskcache.load("thing", "k2") is None  # another key
    assert diskcache.load("other", "k1") is None  # another kind


def test_what_json_would_change_is_not_stored() -> None:
    diskcache.save("thing", "tuple", (1.0, 2.0))  # would come back a list
    diskcache.save("thing", "nan", math.nan)  # NaN != NaN
    diskcache.save("thing", "int-keys", {1: 2.0})  # keys come back as text
    for key in ("tuple", "nan", "int-keys"):
        assert diskcache.load("thing", key) is None


def test_a_damaged_or_foreign_file_is_no_value(_cache: Path) -> None:
    diskcache.save("thing", "k", [1.0])
    path = diskcache.entry_path("thing", "k")
    path.write_text("{not json", encoding="utf-8")
    assert diskcache.load("thing", "k") is None
    path.write_text('{"key": "another", "value": [2.0]}', encoding="utf-8")  # a hash collision, say
    assert diskcache.load("thing", "k") is None
    path.write_text("[1, 2]", encoding="utf-8")
    assert diskcache.load("thing", "k") is None


def test_a_store_that_cannot_be_written_only_means_no_value(_cache: Path) -> None:
    _cache.parent.mkdir(parents=True, exist_ok=True)
    _cache.write_text("a file where the folder should be", encoding="utf-8")
    diskcache.save("thing", "k", [1.0])  # no exception
    assert diskcache.load("thing", "k") is None


def test_stored_computes_once_and_gives_the_stored_value_after() -> None:
    calls: list[int] = []

    def compute() -> list[float]:
        calls.append(1)
        return [1.0 / 7.0, 2.5]

    assert diskcache.stored("thing", "once", compute) == [1.0 / 7.0, 2.5]
    assert diskcache.stored("thing", "once", compute) == [1.0 / 7.0, 2.5]
    assert len(calls) == 1
    assert diskcache.stored("thing", "other", compute) == [1.0 / 7.0, 2.5]
    assert len(calls) == 2


def test_a_source_hash_changes_with_the_source(tmp_path: Path) -> None:
    src = tmp_path / "made.py"
    src.write_text("X = 1\n", encoding="utf-8")
    spec = importlib.util.spec_from_file_location("made", src)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    first = diskcache.source_hash(module)
    assert first == diskcache.source_hash(module)
    diskcache._source_hashes.clear()  # a new process reads the file again
    src.write_text("X = 2\n", encoding="utf-8")
    assert diskcache.source_hash(module) != first
    assert diskcache.source_hash(module, diskcache) != diskcache.source_hash(module)
