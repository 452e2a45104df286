"""The excitation circuit (4.22): 400 Hz PWM with freewheeling diode (mil), duty average (hil)."""

from __future__ import annotations

import numpy as np
import pytest

from auxhil.devices.alternator.machine import field_step

from .alt_helpers import default_params, model, run

MACHINE = default_params().machine
PWM_HZ = 400.0


def pwm_run(duty: float, v: float, periods: int, h: float = 1e-5, i0: float = 0.0) -> np.ndarray:
    period = 1.0 / PWM_HZ
    n = round(periods * period / h)
    i = np.empty(n)
    x = i0
    for k in range(n):
        phase = (k * h) % period
        on = 1.0 if phase < duty * period else 0.0
        x = field_step(x, h, on, v, MACHINE)
        i[k] = x
    return i


@pytest.mark.parametrize("duty", [0.25, 0.5, 0.8])
def test_switched_field_averages_to_the_duty_averaged_voltage(duty: float) -> None:
    v = 14.0
    vfw = MACHINE.freewheel_diode_drop_v
    r_f = MACHINE.rotor_resistance_ohm
    l_f = MACHINE.rotor_inductance_h
    periods = round(10 * l_f / r_f * PWM_HZ)  # ten field time constants
    i = pwm_run(duty, v, periods)
    last = i[-round(1.0 / PWM_HZ / 1e-5):]  # the last PWM period
    mean_expected = (duty * v - (1.0 - duty) * vfw) / r_f
    np.testing.assert_allclose(last.mean(), mean_expected, rtol=0.01)
    # ripple of a first-order circuit under PWM: (V + V_fw) d (1 - d) T / L for T << L / R
    ripple = (v + vfw) * duty * (1.0 - duty) / PWM_HZ / l_f
    np.testing.assert_allclose(np.ptp(last), ripple, rtol=0.1)
    assert last.min() > 0.0  # the freewheeling diode keeps the current flowing while off


def test_freewheeling_current_decays_to_zero_and_never_reverses() -> None:
    i = pwm_run(0.0, 14.0, 200, i0=5.0)
    assert i.min() >= 0.0
    assert i[-1] == 0.0
    # decay from 5 A with tau = L/R and the diode drop: i(t) = (i0 + Vfw/R) e^(-t/tau) - Vfw/R
    tau = MACHINE.rotor_inductance_h / MACHINE.rotor_resistance_ohm
    t = 0.1
    k = round(t / 1e-5) - 1
    vr = MACHINE.freewheel_diode_drop_v / MACHINE.rotor_resistance_ohm
    np.testing.assert_allclose(i[k], (5.0 + vr) * np.exp(-t / tau) - vr, rtol=0.01)


def test_mil_field_ripple_is_at_the_pwm_frequency_and_hil_matches_its_mean() -> None:
    p = default_params(battery={"initial_soc": 0.95, "initial_polarization_v": 1.6})
    h = 2e-5
    r = run(model("mil", p), 0.6, h, 4500.0, {"electrical_load_w": 900.0})
    late = r["t"] > 0.4
    i_f = r["alt_exc_current_a"][late] - r["alt_exc_current_a"][late].mean()
    spectrum = np.abs(np.fft.rfft(i_f * np.hanning(len(i_f))))
    freqs = np.fft.rfftfreq(len(i_f), h)
    band = freqs > 50.0
    np.testing.assert_allclose(freqs[band][np.argmax(spectrum[band])], PWM_HZ, atol=freqs[1])
    q = run(model("hil", p), 0.6, 1.6e-3, 4500.0, {"electrical_load_w": 900.0})
    np.testing.assert_allclose(
        q["alt_exc_current_a"][q["t"] > 0.4].mean(), r["alt_exc_current_a"][late].mean(), rtol=0.05
    )


@pytest.mark.parametrize("h", [2e-5, 1.6e-4, 3e-4])
@pytest.mark.parametrize("duty", [0.1, 0.37, 0.9])
def test_pwm_on_time_is_exact_at_any_step(duty: float, h: float) -> None:
    """Steps that straddle PWM periods still switch the field on for exactly duty x time."""
    m = model("mil")
    x = m.initial_state()
    on_time = 0.0
    n = round(0.1 / h)  # 40 PWM periods
    for k in range(n):
        on, period, latched = m._pwm_on_fraction(k * h, h, x, duty)
        assert 0.0 <= on <= 1.0
        on_time += on * h
        x = x._replace(pwm_period=period, pwm_duty=latched)
    np.testing.assert_allclose(on_time, duty * n * h, rtol=2e-3)
