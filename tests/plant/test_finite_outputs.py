"""Every output of the real plant is finite at every step, whatever the inputs."""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auxhil.config import load_config
from auxhil.plant.plant import build_plant
from auxhil.signals import INPUTS

CONFIG = load_config()
PLANT = build_plant(CONFIG, "hil")

_any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _in_range(name: str) -> st.SearchStrategy[float]:
    sig = INPUTS[name]
    hi = sig.maximum if math.isfinite(sig.maximum) else 1e6
    return st.floats(min_value=sig.minimum, max_value=hi)


frames = st.lists(
    st.dictionaries(st.sampled_from(sorted(INPUTS)), _any_float, max_size=len(INPUTS)),
    min_size=1,
    max_size=40,
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(frames)
def test_outputs_stay_finite_for_arbitrary_inputs(seq: list[dict[str, float]]) -> None:
    PLANT.reset()
    for given_inputs in seq:
        out = PLANT.step(given_inputs)
        bad = {k: v for k, v in out.items() if not math.isfinite(v)}
        assert bad == {}
        assert set(out) == set(PLANT.output_names)


@settings(max_examples=40, deadline=None)
@given(st.fixed_dictionaries({name: _in_range(name) for name in INPUTS}), st.integers(1, 300))
def test_outputs_stay_finite_when_holding_any_legal_operating_point(u: dict[str, float], n: int) -> None:
    PLANT.reset()
    for _ in range(n):
        out = PLANT.step(u)
    assert all(math.isfinite(v) for v in out.values())
