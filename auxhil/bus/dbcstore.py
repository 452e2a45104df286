"""cantools' parsed databases kept between processes: a database file is parsed once, not at every start-up.

``cantools.database.load_file`` parses the shipped DBC in ~6 ms, an OEM database of a few hundred
messages in ~0.5 s, at every start-up of ``run``, ``replay``, ``validate``.  :func:`load_file` keeps
the parsed :class:`cantools.database.Database` as a pickle beside :mod:`auxhil.diskcache`'s entries
(``$AUXHIL_CACHE_DIR`` or ``~/.cache/auxhil``), keyed by the file's bytes, its name's suffix (the
format cantools reads it as), ``strict`` and the installed cantools and Python.  An entry is stored
only when it loads back with the same messages, signals and DBC text as the parsed database, and it
is as trusted as the bytecode beside an installed package: it is the user's own cache.  A store
that cannot be read or written only means the file is parsed, as before.
"""

from __future__ import annotations

import hashlib
import logging
import os
import pickle
import sys
import tempfile
from pathlib import Path
from typing import Any

import cantools

from auxhil import diskcache

LOG = logging.getLogger(__name__)

#: the installed cantools and Python (part of every key): another version parses and pickles differently
_LIBRARY = f"{cantools.__file__}@{os.stat(cantools.__file__).st_mtime_ns}|{sys.version_info[:3]}"


def _path(key: str) -> Path:
    return diskcache.cache_dir() / f"database-{hashlib.sha256(key.encode()).hexdigest()[:24]}.pickle"


def _same(a: Any, b: Any) -> bool:
    """Whether two databases have the same nodes, messages and signals (and DBC text, when they have one)."""
    if repr(a) != repr(b):
        return False
    try:
        return bool(a.as_dbc_string() == b.as_dbc_string())
    except (cantools.database.Error, AttributeError, KeyError, TypeError, ValueError):
        return True  # a database cantools cannot write as DBC: its repr was compared


def load_file(path: Path, strict: bool = False) -> Any:
    """``cantools.database.load_file(path, strict=strict)``, from the store when this file was parsed before."""
    data = path.read_bytes()
    key = f"{hashlib.sha256(data).hexdigest()}|{path.suffix.lower()}|{strict}|{_LIBRARY}"
    store = _path(key)
    try:
        stored_key, db = pickle.loads(store.read_bytes())
        if stored_key == key:
            return db
    except FileNotFoundError:
        pass
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError, IndexError, TypeError,
            ValueError) as err:  # a damaged or foreign entry: parsed again
        LOG.debug("%s: not a stored database (%s), parsing %s", store, err, path)
    db = cantools.database.load_file(str(path), strict=strict)
    _save(store, key, db)
    return db


def _save(store: Path, key: str, db: Any) -> None:
    try:
        blob = pickle.dumps((key, db), protocol=pickle.HIGHEST_PROTOCOL)
        if not _same(pickle.loads(blob)[1], db):
            LOG.debug("%s: a database that does not load back the same, not stored", store)
            return
        store.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=store.parent, prefix=store.name, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(blob)
            os.replace(tmp, store)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except (OSError, pickle.PicklingError, TypeError, AttributeError, RecursionError) as err:
        LOG.debug("%s: cannot store the database (%s)", store, err)
