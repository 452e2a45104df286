"""Small JSON files kept between processes: what a start-up would otherwise recompute.

Each entry is a pure function of its key (the caller puts into the key
everything the value depends on: inputs, the version of the code or library
that computes it), stored under ``$AUXHIL_CACHE_DIR`` (default
``$XDG_CACHE_HOME/auxhil`` or ``~/.cache/auxhil``).  A store that cannot be
read or written (read-only home, a damaged file, another process writing the
same file) only means the value is computed as before: :func:`load` then
gives ``None`` and :func:`save` does nothing.  Writes are atomic (a temporary
file renamed over the old one).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any, TypeVar, cast

LOG = logging.getLogger(__name__)

T = TypeVar("T")


def cache_dir() -> Path:
    """Where the files are stored."""
    explicit = os.environ.get("AUXHIL_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "auxhil"


def entry_path(kind: str, key: str) -> Path:
    """The file of one entry: ``KIND-HASH.json``, the hash of ``key``."""
    return cache_dir() / f"{kind}-{hashlib.sha256(key.encode()).hexdigest()[:24]}.json"


def load(kind: str, key: str) -> Any:
    """The stored value of ``key`` (checked against the key stored beside it), or None."""
    path = entry_path(kind, key)
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(raw, dict) or raw.get("key") != key:
            return None
        return raw["value"]
    except (OSError, ValueError, KeyError) as err:
        if not isinstance(err, FileNotFoundError):
            LOG.debug("%s: not a stored %s (%s), computing it", path, kind, err)
        return None


def save(kind: str, key: str, value: Any) -> None:
    """Store ``value`` under ``key`` when JSON gives it back equal (floats round-trip exactly; a tuple
    would come back a list: not stored); a failure is logged at debug level."""
    path = entry_path(kind, key)
    try:
        text = json.dumps({"key": key, "value": value})
        if json.loads(text)["value"] != value:  # tuples, NaN, non-str keys: what loads back differs
            LOG.debug("%s: a %s that JSON does not give back equal, not stored", path, kind)
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except (OSError, TypeError, ValueError) as err:
        LOG.debug("%s: cannot store %s (%s)", path, kind, err)


def stored(kind: str, key: str, compute: Callable[[], T]) -> T:
    """The stored value of ``key``, else ``compute()``, stored for the next process."""
    value = load(kind, key)
    if value is None:
        value = compute()
        save(kind, key, value)
    return cast(T, value)


_source_hashes: dict[tuple[str, ...], str] = {}


def source_hash(*modules: ModuleType) -> str:
    """A hash of the modules' source files: part of the key of a value their code computes."""
    files = tuple(str(m.__file__) for m in modules)
    digest = _source_hashes.get(files)
    if digest is None:
        h = hashlib.sha256()
        for f in files:
            h.update(Path(f).read_bytes())
        digest = _source_hashes[files] = h.hexdigest()[:16]
    return digest
