"""The bundled Figure 6.4 scenario (thesis 6.1.3): in-cycle torque next to the static torque."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from auxhil.scenario import load_scenario
from auxhil.simulate import run

SCENARIO = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "fig6_4_pump.yaml"


def test_fig6_4_in_cycle_torque_averages_to_the_static_torque() -> None:
    scenario = load_scenario(SCENARIO)
    assert scenario.fidelity == "mil"
    # 25 ms of the 100 ms: the pump turns 20 rev/s, its vanes pass every 5 ms
    result = run(dataclasses.replace(scenario, duration_s=0.025))
    assert result.units[result.columns.index("pump_static_torque_nm")] == "Nm"
    t = result.column("time_s")
    torque = result.column("pump_torque_nm")
    static = result.column("pump_static_torque_nm")
    friction = result.column("pump_friction_torque_nm")
    assert np.all(np.isfinite(torque))
    window = (t >= 0.005 - 1e-12) & (t < 0.025 - 1e-12)  # four vane pitches
    # static torque of (4.39) at standby 4 + boost(4 Nm) 40 = 44 bar, V_p 9.73 cm3/rev, eta 0.85
    np.testing.assert_allclose(result.column("pump_pressure_bar")[window], 44.0, rtol=1e-9)
    expected_static = 9.7337e-6 / (2 * math.pi) * 44e5 / 0.85
    np.testing.assert_allclose(static[window], expected_static, rtol=1e-4)
    # energy balance: the in-cycle torque's mean is the static torque plus the vane friction
    np.testing.assert_allclose(torque[window].mean(), (static + friction)[window].mean(), rtol=0.01)
    # and it really ripples (thesis Figure 6.4): a few per cent peak to peak
    assert 0.02 < np.ptp(torque[window]) / static[window].mean() < 0.2
