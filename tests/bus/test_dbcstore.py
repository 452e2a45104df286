"""Parsed databases kept between processes: the stored one is the parsed one, a changed file is parsed again."""

from __future__ import annotations

import hashlib
import pickle
from pathlib import Path

import cantools
import pytest

from auxhil.bus import dbcstore

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "dbc" / "auxhil.dbc"


@pytest.fixture(autouse=True)
def _cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _frames(db: object) -> list[tuple[str, int, bytes]]:
    """Every message encoded from the middle of each signal's range: what the codec reads of a database."""
    out = []
    for m in db.messages:  # type: ignore[attr-defined]
        values = {s.name: (s.minimum + s.maximum) / 2 if s.minimum is not None and s.maximum is not None else 0
                  for s in m.signals}
        out.append((m.name, m.frame_id, m.encode(values, strict=False)))
    return out


def test_the_stored_database_is_the_parsed_one(tmp_path: Path, _cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    parsed = cantools.database.load_file(str(DBC), strict=False)
    first = dbcstore.load_file(DBC)
    assert len(list(_cache.glob("database-*.pickle"))) == 1

    def parse(*args: object, **kwargs: object) -> object:
        raise AssertionError("parsed again")

    monkeypatch.setattr(cantools.database, "load_file", parse)
    again = dbcstore.load_file(DBC)
    assert again is not first  # from the store
    for db in (first, again):
        assert repr(db) == repr(parsed) and db.as_dbc_string() == parsed.as_dbc_string()
        assert _frames(db) == _frames(parsed)
        assert [m.cycle_time for m in db.messages] == [m.cycle_time for m in parsed.messages]
    changed = tmp_path / "changed.dbc"
    changed.write_bytes(DBC.read_bytes().replace(b"BO_ 256 ", b"BO_ 257 "))
    with pytest.raises(AssertionError, match="parsed again"):  # other bytes: parsed
        dbcstore.load_file(changed)
    with pytest.raises(AssertionError, match="parsed again"):  # the same bytes, strict: another entry
        dbcstore.load_file(DBC, strict=True)


def test_a_damaged_entry_is_parsed_again_and_replaced(_cache: Path) -> None:
    dbcstore.load_file(DBC)
    (entry,) = _cache.glob("database-*.pickle")
    entry.write_bytes(b"not a pickle")
    assert dbcstore.load_file(DBC).as_dbc_string() == cantools.database.load_file(str(DBC)).as_dbc_string()
    key, _ = pickle.loads(entry.read_bytes())
    assert key.startswith(hashlib.sha256(DBC.read_bytes()).hexdigest())


def test_an_unwritable_store_only_means_parsing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(blocker / "sub"))  # below a file: cannot be made
    assert [m.name for m in dbcstore.load_file(DBC).messages] == [m.name for m in
                                                                   cantools.database.load_file(str(DBC)).messages]
