"""The hil frame average away from the shipped parameters: every branch of its kernel.

The hil kernel treats some cases on their own (one and two pistons, whose inertia
torque and crankcase work do not cancel over the cylinders; the ``centre`` pivot;
friction with 1 or 3 Gauss points; an isothermal gas; an accelerating shaft).  Each
is held to the same physics as the shipped case: the frame average is the mean of
the mil in-cycle torque over the frame's angle, and a whole revolution gives the
hand-worked indicated work.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from .compressor_helpers import inputs, mil_frame_mean, model, params, run, shaft_speed, steps_per_rev

LINEAR = {"duty_points": [0.0, 1.0], "stroke_points": [0.0, 1.0]}
FRAME = 0.0016
#: an isothermal vapour (gamma = 1, C chosen so that v_l is R134a's at 3 bar)
ISOTHERMAL = {"refrigerants": {"R134a": {"gamma": 1.0, "C": 0.0684 * 300000.0}}}

VARIANTS: dict[str, dict[str, Any]] = {
    "one_piston": {"cylinders": 1},
    "two_pistons": {"cylinders": 2},
    "centre_pivot": {"pivot": "centre"},
    "one_gauss_point": {"hil_friction_points": 1},
    "three_gauss_points": {"hil_friction_points": 3},
    "isothermal": ISOTHERMAL,
    "crankcase_above_suction": {"crankcase_pressure_pa": 500000.0},
}


@pytest.mark.parametrize("accel", [0.0, 3000.0])
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_hil_frame_average_equals_mean_of_mil_torque(variant: str, accel: float) -> None:
    over = {**LINEAR, **VARIANTS[variant]}
    hil = model("hil", **over)  # friction on, as shipped
    mil = model("mil", **over)
    w = shaft_speed(2500.0)  # 0.63 rad per frame: about every third frame of a piston passes a dead centre
    stroke = 0.7
    u = inputs(w, duty=stroke, accel=accel)
    hs, n = steps_per_rev(w, 2e-5)
    x, _ = run(mil, mil.running_state(stroke, w), u, hs, n)  # settled in-cycle state
    sub = 200
    hil_t, mil_t = [], []
    for frame in range(10):
        x_hil, y_hil = hil.step(frame * FRAME, FRAME, x, u)
        xm, t_mil = mil_frame_mean(mil, x, u, FRAME, sub, w, accel)
        hil_t.append(y_hil["ac_torque_nm"])
        mil_t.append(t_mil)
        # the trapped masses do not depend on the step: the two fidelities end in the same state
        np.testing.assert_allclose(x_hil.mass_kg, xm.mass_kg, rtol=1e-9)
        x = x_hil
    # within 1 % of each frame's torque, or of the mean torque where a frame's torque passes zero
    scale = float(np.mean(np.abs(mil_t)))
    np.testing.assert_allclose(hil_t, mil_t, rtol=0.01, atol=0.01 * scale)


@pytest.mark.parametrize("variant", ["one_piston", "two_pistons", "centre_pivot", "isothermal"])
def test_a_revolution_of_frames_gives_the_hand_worked_mean_torque(variant: str) -> None:
    """Friction off, settled: the frames of one revolution average to N m_d int v dp / 2 pi."""
    c = model("hil", friction_coefficient=0.0, **LINEAR, **VARIANTS[variant])
    w = shaft_speed(1800.0)
    h, n = steps_per_rev(w, FRAME)
    x = c.running_state(0.8, w)
    u = inputs(w, duty=0.8)
    x, _ = run(c, x, u, h, n)  # settle one revolution
    _, y = run(c, x, u, h, n)
    np.testing.assert_allclose(np.mean(y["ac_torque_nm"]), _hand_mean_torque(0.8, **VARIANTS[variant]), rtol=1e-6)


def _hand_mean_torque(stroke: float, **over: Any) -> float:
    """N m_d int v dp / 2 pi from the parameters alone, Nm (m_d: swept mass less the clearance gas)."""
    p = params(**over)
    ref = p.refrigerants[p.refrigerant]
    v_l = (ref.C / p.suction_pressure_pa) ** (1 / ref.gamma)
    v_r = (ref.C / p.discharge_pressure_pa) ** (1 / ref.gamma)
    ar = math.pi * p.bore_m**2 / 4 * p.pitch_radius_m
    tan_max = math.tan(math.radians(p.max_swash_angle_deg))
    k = ar * stroke * tan_max
    v_top = p.clearance_volume_m3 + (ar * tan_max - k if p.pivot == "centre" else 0.0)
    m_d = max(0.0, (v_top + 2 * k) / v_l - v_top / v_r)
    pr = np.linspace(p.suction_pressure_pa, p.discharge_pressure_pa, 200001)
    w_t = float(np.trapezoid((ref.C / pr) ** (1 / ref.gamma), pr))
    return p.cylinders * m_d * w_t / (2 * math.pi)
