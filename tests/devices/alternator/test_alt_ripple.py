"""The mil torque ripple is at 6 (P/2) w_rotor (thesis (6.1)): FFT at two speeds."""

from __future__ import annotations

import numpy as np
import pytest

from auxhil.devices.alternator.machine import TWO_PI, mil_steady_cycle
from auxhil.signals import RPM_TO_RAD_S

from .alt_helpers import default_params, model, run

MACHINE = default_params().machine


@pytest.mark.parametrize("rotor_rpm", [2400.0, 6000.0])
def test_torque_ripple_fundamental_is_six_times_the_electrical_frequency(rotor_rpm: float) -> None:
    w = rotor_rpm * RPM_TO_RAD_S
    periods = 4
    r = mil_steady_cycle(MACHINE, w, 6.0, 14.0, 1e-5, periods=periods)
    ripple = r.torque_trace - r.torque_trace.mean()
    assert ripple.std() > 0.01 * abs(r.torque_em_nm)  # there is a ripple to look at
    spectrum = np.abs(np.fft.rfft(ripple))
    freqs = np.fft.rfftfreq(len(ripple), r.trace_step_s)
    expected_hz = 6.0 * MACHINE.pole_pairs * w / TWO_PI
    peak_hz = freqs[int(np.argmax(spectrum))]
    resolution = freqs[1]
    assert abs(peak_hz - expected_hz) <= 0.5 * resolution, (peak_hz, expected_hz)
    # nothing below the six-pulse frequency: the electrical fundamental is absent from the torque
    below = spectrum[(freqs > 0) & (freqs < 0.9 * expected_hz)]
    assert below.max() < 0.05 * spectrum.max()


def test_dc_link_capacitor_low_pass_filters_the_ripple_into_the_battery() -> None:
    """The B+ node is an RC divider: battery ripple / bridge ripple = 1 / |1 + j w R0 C| at 6 f_e.

    With a 20 mF link the corner (1.3 kHz) sits below the six-pulse frequency at 4500 rotor rpm
    (2.7 kHz); the shipped 1 mF link (26 kHz corner) leaves most of the ripple to the battery.
    """
    c_f = 0.02
    h = 2e-5
    rotor_rpm = 4500.0
    p = default_params(alternator={"dc_link_capacitance_f": c_f},
                       battery={"initial_soc": 0.95, "initial_polarization_v": 1.6})
    r = run(model("mil", p), 0.25, h, rotor_rpm, {"electrical_load_w": 0.0, "alternator_setpoint_v": 16.0})
    f6 = 6.0 * p.machine.pole_pairs * rotor_rpm / 60.0
    late = r["t"] > r["t"][-1] - 135.0 / f6  # 135 ripple periods
    battery = r["battery_current_a"][late]
    bridge = r["alt_current_a"][late]
    freqs = np.fft.rfftfreq(len(battery), h)
    k = int(np.argmin(abs(freqs - f6)))
    ratio = abs(np.fft.rfft(battery - battery.mean())[k]) / abs(np.fft.rfft(bridge - bridge.mean())[k])
    expected = 1.0 / abs(1.0 + 2j * np.pi * f6 * p.battery.series_resistance_ohm * c_f)
    np.testing.assert_allclose(ratio, expected, rtol=0.06)
    assert ratio < 0.5
