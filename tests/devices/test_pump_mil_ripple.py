"""The in-cycle torque's ripple: its period, spectrum and hand-worked waveform.

Thin vanes, zero-lap ports: the torque is that of the two vanes per chamber
that separate intake from discharge pressure (4.61)-(4.63).  With ``s`` the
sawtooth phase of the rising vane in ``[-Delta/2, Delta/2)``:

* ``N = 0 mod 4``: rise and fall are in phase, ``T = b (L_2^2 - L_1^2) dp cos(2 s)``,
  period one pitch, peak-to-peak ``b D dp (1 - cos Delta)``; the ripple's
  fundamental and strongest line is ``N`` x the rotor frequency.
* ``N = 2 mod 4`` (the default 10): the fall lags the rise by half a pitch and
  ``T = b D dp cos(Delta/2) cos(2 s + Delta/2)`` over half a pitch: the line at
  ``N f`` cancels, the strongest is ``2 N f``, peak-to-peak
  ``b D dp cos(Delta/2) (1 - cos(Delta/2))``.

Every case: no line other than the harmonics of ``N f`` (the torque repeats
with the vane pitch).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxhil.devices.pump.geometry import displacement_m3_rad

from .pump_helpers import DEFAULT, cached_fixed_pressure_run

PRESSURE_BAR = 50.0
W = 200.0


def _spectrum(torque: np.ndarray, revs: int = 2) -> np.ndarray:
    """One-sided amplitude spectrum; bin ``k * revs`` is ``k`` x the rotor frequency."""
    return np.abs(np.fft.rfft(torque - torque.mean())) * 2 / len(torque)


def _hand_peak_to_peak(vanes: int) -> float:
    dn = 2 * math.pi / vanes
    d2 = DEFAULT.chamber_major_radius_m**2 - DEFAULT.rotor_radius_m**2
    bd_dp = DEFAULT.chamber_depth_m * d2 * PRESSURE_BAR * 1e5
    if vanes % 4 == 0:
        return bd_dp * (1 - math.cos(dn))
    return bd_dp * math.cos(dn / 2) * (1 - math.cos(dn / 2))


@pytest.mark.parametrize("model", ["ode", "profile"])
@pytest.mark.parametrize("vanes", [8, 10, 12])
def test_ripple_lines_are_harmonics_of_the_vane_pass_frequency(vanes: int, model: str) -> None:
    run = cached_fixed_pressure_run(PRESSURE_BAR, W, model, vanes)
    amp = _spectrum(run.torque_nm)
    k = np.arange(len(amp)) / 2  # multiple of the rotor frequency
    on_harmonic = np.isclose(np.mod(k, vanes), 0.0) | np.isclose(np.mod(k, vanes), vanes)
    assert amp[~on_harmonic].max() < 1e-6 * amp.max()
    strongest = k[amp.argmax()]
    # N = 0 mod 4: the fundamental N f dominates; N = 2 mod 4: it cancels and 2 N f dominates
    assert strongest == (vanes if vanes % 4 == 0 else 2 * vanes)


@pytest.mark.parametrize("vanes", [8, 12])
def test_fundamental_is_n_times_rotor_frequency_in_hz(vanes: int) -> None:
    run = cached_fixed_pressure_run(PRESSURE_BAR, W, "ode", vanes)
    h = run.angle_step_rad / W
    freqs = np.fft.rfftfreq(len(run.torque_nm), h)
    f_peak = freqs[_spectrum(run.torque_nm).argmax()]
    np.testing.assert_allclose(f_peak, vanes * W / (2 * math.pi), rtol=1e-9)


@pytest.mark.parametrize("model", ["ode", "profile"])
@pytest.mark.parametrize("vanes", [8, 10, 12])
def test_ripple_amplitude_matches_the_hand_worked_waveform(vanes: int, model: str) -> None:
    run = cached_fixed_pressure_run(PRESSURE_BAR, W, model, vanes)
    ref = displacement_m3_rad(DEFAULT) * PRESSURE_BAR * 1e5
    # 0.5 deg sampling and the ODE's finite port flow: 3 % of the ripple, 0.2 % of the mean
    np.testing.assert_allclose(np.ptp(run.torque_nm), _hand_peak_to_peak(vanes), rtol=0.03, atol=2e-3 * ref)
