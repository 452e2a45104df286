"""The hand-written JSON of /signals and the stream parses to what json.dumps(jsonable(...)) gives."""

from __future__ import annotations

import json
import math
import random

from auxhil.control.events import jsonable
from auxhil.control.fastjson import frame_message, mapping, number, quoted, signals_answer
from auxhil.signals import INPUTS, OUTPUTS

SPECIAL = [0.0, -0.0, 1.0, -1.5, 1e-300, 5e-324, 1.7976931348623157e308, 1e22, 0.1 + 0.2, 123456789.123456789,
           math.nan, math.inf, -math.inf, 3, True]


def _values(rng: random.Random, names: list[str]) -> dict[str, float]:
    return {n: rng.choice(SPECIAL) if rng.random() < 0.3 else rng.uniform(-1e6, 1e6) for n in names}


def test_the_signals_answer_is_the_json_of_its_values() -> None:
    rng = random.Random(3)
    for _ in range(200):
        inputs, outputs = _values(rng, list(INPUTS)), _values(rng, list(OUTPUTS))
        tick, t = rng.randrange(10**9), rng.choice([0.0, rng.uniform(0, 1e5), math.nan])
        fast = json.loads(signals_answer(tick, t, inputs, outputs))
        slow = json.loads(json.dumps(jsonable({"tick": tick, "time_s": t, "inputs": {k: float(v) for k, v in
                                                                                     inputs.items()},
                                               "outputs": {k: float(v) for k, v in outputs.items()}})))
        assert fast == slow
        assert list(fast["outputs"]) == list(outputs)  # in order


def test_a_stream_message_is_the_json_of_its_values_and_never_nan() -> None:
    rng = random.Random(5)
    names = list(OUTPUTS)[:20]
    keys = [quoted(n) for n in names]
    for _ in range(200):
        values = [float(v) for v in _values(rng, names).values()]
        text = frame_message(7, 0.0112, keys, values)
        assert "NaN" not in text and "Infinity" not in text
        parsed = json.loads(text)
        assert parsed == {"tick": 7, "time_s": 0.0112, "values": jsonable(dict(zip(names, values)))}
    # every float round-trips exactly (float.__repr__ is what json writes)
    for v in (0.1, 1 / 3, 2.0**-1074, 1e16 + 2):
        assert json.loads(number(v)) == v
    assert mapping({'odd "name"': 1.0}) == '{"odd \\"name\\"":1.0}'
