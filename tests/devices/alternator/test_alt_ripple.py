"""The mil torque ripple is at 6 (P/2) w_rotor (thesis (6.1)): FFT at two speeds."""

from __future__ import annotations

import numpy as np
import pytest
from .alt_helpers import default_params

from auxhil.devices.alternator.machine import TWO_PI, mil_steady_cycle
from auxhil.signals import RPM_TO_RAD_S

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
