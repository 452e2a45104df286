"""The JSON of the two hot answers, ``GET /api/v1/signals`` and a stream message, written directly.

Both are flat objects of signal name -> number, the same every time but for
the values.  :func:`json.dumps` over :func:`~auxhil.control.events.jsonable`
walks and type-checks every value and escapes every key each time; here the
keys are escaped once (:func:`quoted`, cached) and each value is written with
``float.__repr__``, which is what :mod:`json` writes for a float, or ``null``
where it is not finite (NaN and infinities are not JSON).  The text parses to
what ``json.dumps(jsonable(...))`` gives (tested); it costs the server's
thread, and so the GIL the frame waits for, about a third as much
(``benchmarks/control_cpu.py``).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence

#: escaped keys by name (signal names: a few hundred at most)
_KEYS: dict[str, str] = {}
_MAX_KEYS = 4096


def quoted(name: str) -> str:
    """``"name":`` with the name escaped as JSON (signal names never need it, but the answer stays valid)."""
    key = _KEYS.get(name)
    if key is None:
        key = json.dumps(name) + ":"
        if len(_KEYS) < _MAX_KEYS:
            _KEYS[name] = key
    return key


def number(value: float) -> str:
    """A finite number as :mod:`json` writes a float; ``null`` otherwise."""
    v = float(value)
    return repr(v) if v - v == 0.0 else "null"  # inf - inf and NaN - NaN are NaN


def pairs(keys: Sequence[str], values: Iterable[float]) -> str:
    """``"a":1.0,"b":null`` for already :func:`quoted` ``keys`` and their values, in order."""
    # a finite float is written at once; anything else (an int, NaN, an infinity) through number()
    return ",".join([k + (repr(v) if v.__class__ is float and v - v == 0.0 else number(v))
                     for k, v in zip(keys, values)])


def mapping(values: Mapping[str, float]) -> str:
    """A flat mapping of name -> number as a JSON object."""
    keys = _KEYS
    return "{" + ",".join([(keys.get(k) or quoted(k))
                           + (repr(v) if v.__class__ is float and v - v == 0.0 else number(v))
                           for k, v in values.items()]) + "}"


def frame_message(tick: int, time_s: float, keys: Sequence[str], values: Iterable[float]) -> str:
    """A stream message ``{"tick", "time_s", "values": {...}}`` for :func:`quoted` ``keys``."""
    return f'{{"tick":{int(tick)},"time_s":{number(time_s)},"values":{{{pairs(keys, values)}}}}}'


def signals_answer(tick: int, time_s: float, inputs: Mapping[str, float], outputs: Mapping[str, float]) -> str:
    """``GET /api/v1/signals``: ``{"tick", "time_s", "inputs": {...}, "outputs": {...}}``."""
    return (f'{{"tick":{int(tick)},"time_s":{number(time_s)},"inputs":{mapping(inputs)},'
            f'"outputs":{mapping(outputs)}}}')
