"""``fallback: hold``: a timed-out input keeps its last value, and is still flagged."""

from __future__ import annotations

import pytest

from auxhil.config import load_config
from auxhil.errors import ConfigError
from auxhil.testing import SimHarness


@pytest.mark.parametrize(("fallback", "expected_rpm"), [("hold", 2500.0), (None, 800.0), (1200.0, 1200.0)])
def test_a_silent_engine_frame_falls_back_as_configured(fallback: object, expected_rpm: float) -> None:
    with SimHarness(overrides={"mapping.inputs.engine_speed_rpm.fallback": fallback}) as sim:
        assert sim.config.inputs.engine_speed_rpm == 800.0  # the default fallback of the inputs section
        sim.ecu.set(engine_speed_rpm=2500)
        sim.wait_until("engine_speed_rpm", lambda rpm: abs(rpm - 2500) < 1, timeout_s=1.0)
        sim.ecu.silence("engine_speed_rpm")
        bit = sim.codec.timeout_bit("engine_speed_rpm")
        sim.wait_until("TimeoutFlags", lambda flags: int(flags) & bit, timeout_s=1.0)
        sim.run_for(0.2)
        assert sim.outputs["engine_speed_rpm"] == pytest.approx(expected_rpm, abs=0.5)
        assert "engine_speed_rpm" in sim.codec.timed_out


def test_a_fallback_that_is_neither_a_number_nor_hold_is_refused() -> None:
    expected = r"mapping.inputs.engine_speed_rpm.fallback: expected a number or one of 'hold' or null, but got 'keep'"
    with pytest.raises(ConfigError, match=expected):
        load_config(overrides={"mapping.inputs.engine_speed_rpm.fallback": "keep"})
