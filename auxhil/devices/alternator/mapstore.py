"""The hil bridge map kept on disk between processes, so that a process does not regenerate it at start.

Generating the map (:func:`.hilmap.generate`) takes 0.2 s, the largest part of
the start-up of ``auxhil run``, ``replay`` and ``simulate``.  The map is a pure
function of its key (:func:`.hilmap.map_key`) and of the code that computes it,
so :func:`bridge_map` stores it once as JSON (floats as ``repr``, which
round-trips exactly) under ``$AUXHIL_CACHE_DIR`` (default
``$XDG_CACHE_HOME/auxhil`` or ``~/.cache/auxhil``), named by a hash of the key
and of the sources of :mod:`.hilmap` and :mod:`.stator`: a change of either
code or parameters gives a new file.  A store that cannot be read or written
(read-only home, a damaged file) only means the map is generated as before.
It shares :mod:`.hilmap`'s in-process cache, so both functions give the same object.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from pathlib import Path

from auxhil import diskcache
from auxhil.devices.alternator import hilmap, stator
from auxhil.devices.alternator.hilmap import BridgeMap, generate, map_key
from auxhil.devices.alternator.machine import MachineParams

LOG = logging.getLogger(__name__)

#: bump to drop every stored map (a change of the file format)
FORMAT = 1


def store_path(key: tuple[float | int, ...]) -> Path:
    """The file of the map of ``key`` for the current code."""
    code = f"{FORMAT}|{diskcache.source_hash(hilmap, stator)}"
    name = hashlib.sha256((code + repr(key)).encode()).hexdigest()[:24]
    return diskcache.cache_dir() / f"bridge-map-{name}.json"


def _load(path: Path, key: tuple[float | int, ...]) -> BridgeMap | None:
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
        if tuple(raw["key"]) != key:
            return None
        return BridgeMap(
            x_step=float(raw["x_step"]), n_a=int(raw["n_a"]), y0=float(raw["y0"]), y_step=float(raw["y_step"]),
            n_b=int(raw["n_b"]), g=tuple(tuple(map(float, r)) for r in raw["g"]),
            h=tuple(tuple(map(float, r)) for r in raw["h"]), key=key,
        )
    except (OSError, ValueError, KeyError, TypeError) as err:
        if not isinstance(err, FileNotFoundError):
            LOG.debug("%s: not a stored bridge map (%s), generating it", path, err)
        return None


def _save(path: Path, bmap: BridgeMap) -> None:
    data = {"x_step": bmap.x_step, "n_a": bmap.n_a, "y0": bmap.y0, "y_step": bmap.y_step, "n_b": bmap.n_b,
            "g": bmap.g, "h": bmap.h, "key": list(bmap.key)}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh)
        os.replace(tmp, path)  # atomic: a concurrent reader sees the whole file or none
    except OSError as err:
        LOG.debug("%s: bridge map not stored (%s)", path, err)


def bridge_map(p: MachineParams, omega_m_max: float) -> BridgeMap:
    """:func:`.hilmap.bridge_map`, read from the store when it holds this map, else generated and stored."""
    key = map_key(p, omega_m_max)
    with hilmap._LOCK:
        cached = hilmap._CACHE.get(key)
        if cached is None:
            path = store_path(key)
            cached = _load(path, key)
            if cached is None:
                cached = generate(key)
                _save(path, cached)
            hilmap._CACHE[key] = cached
    return cached
