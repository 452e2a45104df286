"""The hil frame's written-out mean sweep equals the readable kernel over the operating range.

The readable :func:`auxhil.devices.compressor.kernel.sweep_mean` is the model;
:class:`auxhil.devices.compressor.fast.FastMeanKernel` is its written-out copy
for the real-time frame, :func:`auxhil.devices.compressor.fast.sweep_instant`
that of :func:`~auxhil.devices.compressor.kernel.sweep_instant` for the mil step.
Each pair is compared on the masses after the sweep, the torque and the discharged
mass, for any angle, sweep, stroke, speed and acceleration, from settled and from
arbitrary trapped masses, for each pivot,
piston count and with and without friction.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auxhil.devices.compressor import fast as fast_kernels
from auxhil.devices.compressor.fast import FastMeanKernel
from auxhil.devices.compressor.kernel import MAX_SWEEP_RAD, gauss_legendre, sweep_instant, sweep_mean

from .compressor_helpers import inputs, model

#: rtol of the comparison; the absolute floor (for results that cancel to ~0, e.g. at zero
#: stroke) is that share of the full-stroke scale: N p_r A_p r tan(alpha_max) for the torque,
#: the mass of a full cylinder at discharge for the masses
RTOL = 1e-12
#: the hil frame's sweep: from 0.01 rad (the shaft at 6 rad/s, an engine far below idle) to the
#: longest pass; a shorter sweep's mean torque is a difference quotient of the gas work, whose
#: rounding the two kernels share at 1e-16 of p V, not 1e-12 of the torque
MIN_SWEEP_RAD = 0.01

VARIANTS = {
    "shipped": model("hil"),
    "centre pivot": model("hil", pivot="centre"),
    "one piston": model("hil", cylinders=1),
    "two pistons": model("hil", cylinders=2),
    "no friction": model("hil", friction_coefficient=0.0),
    "four Gauss points": model("hil", hil_friction_points=4),
}


def _compare(name: str, theta: float, dtheta: float, stroke: float, w: float, wdot: float, scale: float) -> None:
    c = VARIANTS[name]
    x = c.running_state(stroke, w)
    # trapped masses from the settled ones scaled (off the valve limits, or beyond them: clipped)
    mass = tuple(m * (1.0 + scale * math.sin(3.0 * i + 1.0)) for i, m in enumerate(x.mass_kg))
    ref = sweep_mean(c.cylinders, theta, dtheta, mass, x.alpha_rad, w, wdot)
    fast = c._fast(theta, dtheta, mass, x.alpha_rad, w, wdot)
    _, v_max = c.volume_range_m3(c.alpha_max)
    floor_nm = RTOL * c.n * c.p_r * c.area_m2 * c.r * c.tan_max
    floor_kg = RTOL * v_max / c.v_r
    np.testing.assert_allclose(fast.mass_kg, ref.mass_kg, rtol=RTOL, atol=floor_kg)
    np.testing.assert_allclose(fast.torque_nm, ref.torque_nm, rtol=RTOL, atol=floor_nm)
    np.testing.assert_allclose(fast.discharged_kg, ref.discharged_kg, rtol=RTOL, atol=floor_kg)
    np.testing.assert_allclose(fast.indicated_j, ref.indicated_j, rtol=RTOL, atol=floor_nm * dtheta)


@pytest.mark.parametrize("name", sorted(VARIANTS))
@pytest.mark.parametrize("stroke", [0.0, 0.05, 0.4, 1.0])
@pytest.mark.parametrize("dtheta", [MIN_SWEEP_RAD, 0.05, 0.5, 2.0, MAX_SWEEP_RAD])
def test_fast_equals_readable_on_a_grid(name: str, stroke: float, dtheta: float) -> None:
    for theta in np.linspace(0.0, 2.0 * math.pi, 13, endpoint=False):
        for w, wdot in ((0.0, 0.0), (80.0, 0.0), (400.0, 3000.0), (900.0, -5000.0)):
            for scale in (0.0, 0.3, -0.6):
                _compare(name, float(theta), dtheta, stroke, w, wdot, scale)


@settings(max_examples=300, deadline=None)
@given(
    name=st.sampled_from(sorted(VARIANTS)),
    theta=st.floats(0.0, 2.0 * math.pi, exclude_max=True),
    dtheta=st.floats(MIN_SWEEP_RAD, MAX_SWEEP_RAD),
    stroke=st.floats(0.0, 1.0),
    w=st.floats(0.0, 1000.0),
    wdot=st.floats(-1e4, 1e4),
    scale=st.floats(-0.9, 2.0),
)
def test_fast_equals_readable_anywhere(
    name: str, theta: float, dtheta: float, stroke: float, w: float, wdot: float, scale: float
) -> None:
    _compare(name, theta, dtheta, stroke, w, wdot, scale)


def test_the_hil_step_uses_a_kernel_equal_to_the_readable_one() -> None:
    """A frame of the model at 2000 rpm engine speed: its torque is the readable kernel's mean sweep."""
    c = VARIANTS["shipped"]
    w = 2000.0 * 1.5 * math.pi / 30.0
    x = c.running_state(0.6, w)
    ref = sweep_mean(c.cylinders, x.theta_rad, w * 0.0016, x.mass_kg, x.alpha_rad, w, 0.0)
    x_next, y = c.step(0.0, 0.0016, x, inputs(w, duty=1.0))
    np.testing.assert_allclose(x_next.mass_kg, ref.mass_kg, rtol=RTOL)
    np.testing.assert_allclose(y["ac_torque_nm"], ref.torque_nm, rtol=RTOL)


@pytest.mark.parametrize("name", sorted(VARIANTS))
@pytest.mark.parametrize("dtheta", [MIN_SWEEP_RAD, 0.5, MAX_SWEEP_RAD])
def test_fast_equals_readable_at_valve_pressures_off_the_lines(name: str, dtheta: float) -> None:
    """With valve losses the valves hold the cylinders below p_l and above p_r: both kernels alike."""
    c = VARIANTS[name]
    # 20 % under the suction pressure, 8 % over the discharge pressure (the crankcase now above suction)
    p_l, p_r = 0.8 * c.p_l, 1.08 * c.p_r
    bank = dataclasses.replace(c.cylinders, p_l=p_l, p_r=p_r)
    fast = FastMeanKernel(c.cylinders)
    fast.set_valve_pressures(p_l, p_r)
    floor_nm = RTOL * c.n * c.p_r * c.area_m2 * c.r * c.tan_max
    _, v_max = c.volume_range_m3(c.alpha_max)
    floor_kg = RTOL * v_max / c.v_r
    for stroke in (0.05, 0.6, 1.0):
        x = c.running_state(stroke, 300.0)
        for theta in np.linspace(0.0, 2.0 * math.pi, 7, endpoint=False):
            for scale in (0.0, 0.3, -0.6):
                mass = tuple(m * (1.0 + scale * math.sin(3.0 * i + 1.0)) for i, m in enumerate(x.mass_kg))
                ref = sweep_mean(bank, float(theta), dtheta, mass, x.alpha_rad, 300.0, 2000.0)
                got = fast(float(theta), dtheta, mass, x.alpha_rad, 300.0, 2000.0)
                np.testing.assert_allclose(got.mass_kg, ref.mass_kg, rtol=RTOL, atol=floor_kg)
                np.testing.assert_allclose(got.torque_nm, ref.torque_nm, rtol=RTOL, atol=floor_nm)
                np.testing.assert_allclose(got.discharged_kg, ref.discharged_kg, rtol=RTOL, atol=floor_kg)
                np.testing.assert_allclose(got.indicated_j, ref.indicated_j, rtol=RTOL, atol=floor_nm * dtheta)


def _compare_instant(name: str, theta: float, dtheta: float, stroke: float, w: float, wdot: float, scale: float,
                     valves: tuple[float, float] = (1.0, 1.0)) -> None:
    c = VARIANTS[name]
    bank = c.cylinders.at_valves(valves[0] * c.p_l, valves[1] * c.p_r)
    assert bank == dataclasses.replace(c.cylinders, p_l=valves[0] * c.p_l, p_r=valves[1] * c.p_r)
    x = c.running_state(stroke, w)
    mass = tuple(m * (1.0 + scale * math.sin(3.0 * i + 1.0)) for i, m in enumerate(x.mass_kg))
    ref = sweep_instant(bank, theta, dtheta, mass, x.alpha_rad, w, wdot)
    got = fast_kernels.sweep_instant(bank, theta, dtheta, mass, x.alpha_rad, w, wdot)
    # the same operations in the same order: equal to the last bit, asserted with the standard's rtol
    np.testing.assert_allclose(got.mass_kg, ref.mass_kg, rtol=RTOL, atol=0.0)
    np.testing.assert_allclose(
        [got.torque_nm, got.discharged_kg, got.indicated_j],
        [ref.torque_nm, ref.discharged_kg, ref.indicated_j], rtol=RTOL, atol=0.0,
    )


@pytest.mark.parametrize("name", sorted(VARIANTS))
@pytest.mark.parametrize("stroke", [0.0, 0.4, 1.0])
@pytest.mark.parametrize("dtheta", [0.0, 1e-4, 0.0063, 0.5, 3.0])
def test_written_out_instant_sweep_equals_readable_on_a_grid(name: str, stroke: float, dtheta: float) -> None:
    for theta in np.linspace(0.0, 2.0 * math.pi, 13, endpoint=False):
        for w, wdot in ((0.0, 0.0), (80.0, 0.0), (400.0, 3000.0), (900.0, -5000.0)):
            for scale in (0.0, 0.3, -0.6):
                _compare_instant(name, float(theta), dtheta, stroke, w, wdot, scale)
                _compare_instant(name, float(theta), dtheta, stroke, w, wdot, scale, valves=(0.8, 1.08))


@settings(max_examples=300, deadline=None)
@given(
    name=st.sampled_from(sorted(VARIANTS)),
    theta=st.floats(0.0, 2.0 * math.pi, exclude_max=True),
    dtheta=st.floats(0.0, 3.1),
    stroke=st.floats(0.0, 1.0),
    w=st.floats(0.0, 1000.0),
    wdot=st.floats(-1e4, 1e4),
    scale=st.floats(-0.9, 2.0),
    suction=st.floats(0.5, 1.0),
    discharge=st.floats(1.0, 1.3),
)
def test_written_out_instant_sweep_equals_readable_anywhere(
    name: str, theta: float, dtheta: float, stroke: float, w: float, wdot: float, scale: float,
    suction: float, discharge: float,
) -> None:
    _compare_instant(name, theta, dtheta, stroke, w, wdot, scale, valves=(suction, discharge))


@pytest.mark.parametrize("n", range(1, 9))
def test_the_gauss_legendre_rule_is_numpys_and_integrates_polynomials_of_degree_2n_minus_1(n: int) -> None:
    nodes, weights = gauss_legendre(n)
    ref_nodes, ref_weights = np.polynomial.legendre.leggauss(n)
    np.testing.assert_allclose(nodes, ref_nodes, rtol=0, atol=5e-16)
    np.testing.assert_allclose(weights, ref_weights, rtol=0, atol=5e-16)
    for degree in range(2 * n):  # int_-1^1 x^d dx = 2 / (d + 1) for even d, 0 for odd d
        exact = 2.0 / (degree + 1) if degree % 2 == 0 else 0.0
        assert math.isclose(sum(w * x**degree for x, w in zip(nodes, weights)), exact, rel_tol=1e-13, abs_tol=1e-15)
