"""Pickles in pieces: an object graph from another process, loaded without holding the interpreter long.

``pickle.loads`` is one C call that never lets another thread run: a plant
built in the reload's child process with a 200 x 50 alternator bridge map
(about 100,000 floats in nested tuples) holds the interpreter's lock for
~9 ms while it loads, six frames of 1.6 ms.  :func:`dumps` cuts the graph at
every instance of a class, every tuple, list or dict of at least
:data:`PIECE_ITEMS` items and every one whose items are containers (so that
each row of a grid is a piece): each is pickled on its own (the pieces it holds
replaced by their numbers, ``persistent_id``), children before parents, the
root last.  A graph with a cycle through such an object goes as one piece.
:func:`loads` loads the pieces in that order, one short C call each (tens of
microseconds); between two calls the loop's thread takes the lock within
the interpreter's switch interval.  Shared objects stay shared (one piece
each).  The result equals ``pickle.loads(pickle.dumps(obj))``.

Across a pipe the pieces travel as one byte string, each behind its length
(:func:`join`, :func:`split`): a list of pieces pickled as a whole would be
one more C call of ~1 ms for a 1 MB plant, splitting is one short slice per
piece.
"""

from __future__ import annotations

import io
import math
import pickle
import types
from collections.abc import Callable
from typing import Any

from auxhil.errors import AuxhilError

#: a tuple or list with this many items or more is a piece of its own
PIECE_ITEMS = 16
#: bytes of the length in front of each piece in :func:`join`
_LENGTH_BYTES = 8


class _Pickler(pickle.Pickler):
    """Pickles one piece; the large containers inside it become pieces of their own (before it)."""

    def __init__(self, file: io.BytesIO, root: object, pieces: list[bytes], numbers: dict[int, int],
                 open_ids: set[int], kept: list[object]) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self._root = root
        self._pieces = pieces
        self._numbers = numbers
        self._open = open_ids
        self._kept = kept

    def persistent_id(self, obj: Any) -> int | None:
        if obj is self._root or not _cut(obj):
            return None
        key = id(obj)
        number = self._numbers.get(key)
        if number is None:
            if key in self._open:  # an object inside itself: pieces cannot refer to a later one
                raise _CycleError
            number = _dump(obj, self._pieces, self._numbers, self._open, self._kept)
        return number


class _CycleError(AuxhilError):
    """The graph holds a cycle through a cut object: it goes as one piece."""


#: objects that pickle as a reference (by name), never cut
_BY_NAME = (type, types.FunctionType, types.BuiltinFunctionType, types.MethodType, types.ModuleType)


_CONTAINERS = (tuple, list, dict)


def _cut(obj: object) -> bool:
    """Whether ``obj`` is a piece of its own: an instance of a class, a large tuple, list or dict, or one of
    containers (a grid: each of its rows is then a piece)."""
    kind = type(obj)
    if kind is tuple or kind is list:
        n = len(obj)  # type: ignore[arg-type]
        return n >= PIECE_ITEMS or (n >= 2 and type(obj[0]) in _CONTAINERS)  # type: ignore[index]
    if kind is dict:
        n = len(obj)  # type: ignore[arg-type]
        return n >= PIECE_ITEMS or (n >= 2 and type(next(iter(obj.values()))) in _CONTAINERS)  # type: ignore[attr-defined]
    # an instance: its attributes in a __dict__, or in the C fields of a class of the compiled build
    return (hasattr(obj, "__dict__") or hasattr(kind, "__mypyc_attrs__")) and not isinstance(obj, _BY_NAME)


def _dump(obj: object, pieces: list[bytes], numbers: dict[int, int], open_ids: set[int],
          kept: list[object]) -> int:
    open_ids.add(id(obj))
    buffer = io.BytesIO()
    _Pickler(buffer, obj, pieces, numbers, open_ids, kept).dump(obj)
    open_ids.discard(id(obj))
    pieces.append(buffer.getvalue())
    numbers[id(obj)] = len(pieces) - 1
    kept.append(obj)
    return len(pieces) - 1


def dumps(obj: object) -> list[bytes]:
    """``obj`` as pickled pieces (children first, ``obj`` last), for :func:`loads`."""
    pieces: list[bytes] = []
    # ids are keys only while dumping, and every piece's object is kept alive until then: an object's state
    # may be made for its pickle (a compiled class's __getstate__), and a dead one's id can come back
    try:
        _dump(obj, pieces, {}, set(), [])
    except _CycleError:
        return [pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)]
    return pieces


class _Unpickler(pickle.Unpickler):
    def __init__(self, data: bytes, loaded: list[Any]) -> None:
        super().__init__(io.BytesIO(data))
        self._loaded = loaded

    def persistent_load(self, pid: Any) -> Any:
        if not isinstance(pid, int) or not 0 <= pid < len(self._loaded):
            raise pickle.UnpicklingError(f"expected a piece number below {len(self._loaded)}, but got {pid!r}")
        return self._loaded[pid]


def loads(pieces: list[bytes]) -> Any:
    """The object :func:`dumps` cut into ``pieces``, loaded one piece at a time."""
    loader = Loader(pieces)
    loader.run(math.inf, lambda: 0.0)
    return loader.result()


class Loader:
    """:func:`loads` a few pieces at a time: :meth:`run` loads until a time, :meth:`result` gives the object.

    The daemon's loop loads a reloaded plant so, in the slack of its frames: no other thread then holds the
    interpreter while a frame runs.
    """

    def __init__(self, pieces: list[bytes]) -> None:
        self._pieces = pieces
        self._loaded: list[Any] = []

    @property
    def done(self) -> bool:
        return len(self._loaded) == len(self._pieces)

    @property
    def left(self) -> int:
        """Pieces not loaded yet."""
        return len(self._pieces) - len(self._loaded)

    def run(self, until: float, now: Callable[[], float]) -> bool:
        """Load pieces (at least one) until ``now()`` reaches ``until``; True when every piece is loaded."""
        pieces, loaded = self._pieces, self._loaded
        while len(loaded) < len(pieces):
            loaded.append(_Unpickler(pieces[len(loaded)], loaded).load())
            if now() >= until:
                break
        return len(loaded) == len(pieces)

    def result(self) -> Any:
        """The loaded object (every piece must be loaded)."""
        if not self._pieces:
            raise pickle.UnpicklingError("expected at least one piece, but got none")
        if not self.done:
            raise pickle.UnpicklingError(f"expected every piece loaded, but {self.left} are left")
        return self._loaded[-1]


def join(pieces: list[bytes]) -> bytes:
    """The pieces as one byte string, each behind its length (for :func:`split`)."""
    return b"".join(len(p).to_bytes(_LENGTH_BYTES, "little") + p for p in pieces)


def split(data: bytes | memoryview, start: int = 0) -> list[bytes]:
    """The pieces :func:`join` made, from ``data[start:]``; a cut-off or damaged string is an UnpicklingError."""
    view = memoryview(data)
    out: list[bytes] = []
    i = start
    end = len(view)
    while i < end:
        if i + _LENGTH_BYTES > end:
            raise pickle.UnpicklingError(f"expected a piece length at byte {i}, but the data ends at {end}")
        n = int.from_bytes(view[i : i + _LENGTH_BYTES], "little")
        i += _LENGTH_BYTES
        if i + n > end:
            raise pickle.UnpicklingError(f"expected a piece of {n} bytes at byte {i}, but the data ends at {end}")
        out.append(bytes(view[i : i + n]))  # one short copy per piece, the loop may run between two
        i += n
    return out
