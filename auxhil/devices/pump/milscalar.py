"""The mil pump's per-step seal update written out over the seals in scalar ``math``.

:meth:`PumpMil.step <auxhil.devices.pump.mil.PumpMil.step>` with
``pressure_model: ode`` spends most of its time in numpy calls on arrays of
ten seals (60 calls per 20 us step): at that size each call's overhead is far
more than its arithmetic.  :func:`ode_step` does the same substeps (volume
change at constant mass, then the backward-Euler orifice exchange, see
:mod:`auxhil.devices.pump.mil`), the pressure torque and the friction lookup,
seal by seal with ``math``: 20 us against 45 us per 20 us pump step (default
pump at 400 rad/s), which takes the mil simulation from 0.14x to 0.24x real
time with the alternator at its own step (``docs/speed.md``).

It is the readable :meth:`PumpMil.seal_step` operation for operation, except
where numpy and ``math`` round differently: ``np.log``/``np.cos``/``np.sin``
against ``math`` (last bit), ``np.interp``'s own formula for the port and
friction tables, and ``np.dot``'s pairwise summation of the torque.  The
outputs agree with the numpy path to ``rtol = 1e-12`` and its seal pressures
to ``1e-11`` over thousands of steps (``tests/devices/test_pump_mil_scalar.py``):
the seal step is implicit and contracting, so last-bit differences do not grow.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from auxhil.devices.pump.mil import PumpMil

PI = math.pi


def _interp(x: float, xp: Sequence[float], fp: Sequence[float]) -> float:
    """``np.interp`` for one point inside or at the ends of the table."""
    if x <= xp[0]:
        return fp[0]
    if x >= xp[-1]:
        return fp[-1]
    j = bisect_right(xp, x) - 1
    x0 = xp[j]
    return fp[j] + (fp[j + 1] - fp[j]) * (x - x0) / (xp[j + 1] - x0)


class ScalarSeals:
    """The constants of one :class:`PumpMil` as Python floats, and its written-out step."""

    def __init__(self, model: PumpMil) -> None:
        p = model.params
        self.offsets = [float(v) for v in model.offsets]
        self.beta = model.beta
        self.intake = model.intake_pa
        self.cavitation = model.cavitation_pa
        self.port_x = [float(v) for v in model._port_x]
        self.port_in = [float(v) for v in model._port_in]
        self.port_out = [float(v) for v in model._port_out]
        self.fric_x = [float(v) for v in model._fric_x]
        self.fric_y = [float(v) for v in model._fric_y]
        self.pitch = model.pitch
        dn = p.pitch_rad
        self.dn = dn
        self.vol_k = 0.25 * p.chamber_depth_m * (p.chamber_major_radius_m**2 - p.rotor_radius_m**2)
        self.sin_dn = math.sin(dn)
        self.moment_k = 0.5 * p.chamber_depth_m * (p.chamber_major_radius_m**2 - p.rotor_radius_m**2)
        #: N/2 with an even vane count (the two chambers in step), 0 with an odd one
        self.half = p.vanes // 2 if p.vanes % 2 == 0 else 0

    def volume(self, trailing: float) -> float:
        """:func:`~auxhil.devices.pump.geometry.seal_volume_m3` of one seal."""
        return self.vol_k * (self.dn - self.sin_dn * math.cos(2.0 * trailing + self.dn))

    def substeps(self, theta: float, dtheta: float, n_sub: int, hs: float, pressures: Sequence[float],
                 discharge_pa: float) -> tuple[float, list[float]]:
        """``n_sub`` seal substeps from rotor angle ``theta``: the new angle (not wrapped) and pressures.

        :meth:`volume` and the two port lookups (:func:`_interp` on the one port table, so one
        bisection for both) are written out: 30 calls per 20 us step fewer.
        """
        offsets = self.offsets
        beta = self.beta
        intake = self.intake
        cav = self.cavitation
        px, pin, pout = self.port_x, self.port_in, self.port_out
        x_lo, x_hi = px[0], px[-1]
        vol_k, dn, sin_dn = self.vol_k, self.dn, self.sin_dn
        log, fmod, cos, sqrt, copysign = math.log, math.fmod, math.cos, math.sqrt, math.copysign
        p = list(pressures)
        half = self.half
        if half and p[:half] == p[half:]:  # the two chambers in step (module doc): one of them
            offsets = offsets[:half]
            p = p[:half]
        else:
            half = 0
        v = [vol_k * (dn - sin_dn * cos(2.0 * (theta + o) + dn)) for o in offsets]
        for _ in range(n_sub):
            theta_new = theta + dtheta
            for i, o in enumerate(offsets):
                t_old = theta + o
                t_new = theta_new + o
                v_old = v[i]
                v_new = vol_k * (dn - sin_dn * cos(2.0 * t_new + dn))  # volume(t_new)
                p_star = p[i] - beta * log(v_new / v_old)
                a = fmod(0.5 * (t_old + t_new), PI)
                if a <= x_lo:
                    g_in, g_out = pin[0], pout[0]
                elif a >= x_hi:
                    g_in, g_out = pin[-1], pout[-1]
                else:
                    j = bisect_right(px, a) - 1
                    x0 = px[j]
                    dx = px[j + 1] - x0
                    g_in = pin[j] + (pin[j + 1] - pin[j]) * (a - x0) / dx
                    g_out = pout[j] + (pout[j + 1] - pout[j]) * (a - x0) / dx
                p_b = intake if g_in >= g_out else discharge_pa
                g = (beta * hs / (0.5 * (v_old + v_new))) * (g_in + g_out)
                d = p_b - p_star
                ad = abs(d)
                z = 2.0 * ad / (g + sqrt(g * g + 4.0 * ad) + 1e-300)
                out = p_b - copysign(z * z, d) if d != 0.0 else p_b
                p[i] = cav if out < cav else out  # np.maximum: a NaN stays NaN (the plant guard sees it)
                v[i] = v_new
            theta = theta_new
        return theta, (p + p if half else p)

    def pressure_torque(self, theta: float, p: Sequence[float]) -> float:
        """(4.61)-(4.63) over all vanes before the efficiency, Nm (:meth:`PumpMil.pressure_torque_nm`)."""
        k = self.moment_k
        total = 0.0
        half = self.half
        if half and p[:half] == p[half:]:  # the second chamber's vanes carry the first's torque (module doc)
            prev = p[half - 1]
            for o, pi in zip(self.offsets[:half], p):
                s = math.sin(theta + o)
                total += k * s * s * (pi - prev)
                prev = pi
            return 2.0 * total
        prev = p[-1]
        for o, pi in zip(self.offsets, p):
            s = math.sin(theta + o)
            total += k * s * s * (pi - prev)
            prev = pi
        return total

    def friction_per_w2(self, theta: float) -> float:
        """:meth:`PumpMil.friction_per_w2`."""
        return _interp(math.fmod(theta, self.pitch), self.fric_x, self.fric_y)
