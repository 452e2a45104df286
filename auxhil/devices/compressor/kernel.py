"""The cylinder kernel: the compressor's in-cycle physics, one readable function per idea.

The trapped mass ``m`` of each cylinder is the state.  While both valves are
shut the gas follows ``p = C (V/m)^-gamma``; the ideal valves keep ``p`` in
``[p_l, p_r]``, so on a stretch of monotonic volume the mass after it is
``clip(m, V / v_l, V / v_r)`` exactly and the work ``int p dV`` has a closed
form (:func:`stretch`).  A sweep of the shaft is cut at the dead centre it
passes (at most one: sweeps are shorter than pi), so the update is exact for
any step.

* :func:`sweep_instant` publishes the instantaneous torque at the start (mil);
* :func:`sweep_mean` the mean over the swept angle (hil): gas work in closed
  form, the piston inertia analytically, the slipper friction by
  Gauss-Legendre quadrature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Final, NamedTuple

#: 2 pi and pi, written as literals (the values of ``2.0 * math.pi`` and ``math.pi``): the compiled build
#: inlines a literal ``Final`` where a module imports it, instead of looking the name up at every use
TWO_PI: Final = 6.283185307179586
PI: Final = 3.141592653589793
#: longest angle one kernel pass sweeps, rad (< pi: at most one dead centre per pass)
MAX_SWEEP_RAD: Final = 3.0


@dataclass(frozen=True)
class Cylinders:
    """What the kernels read: the cylinder bank's constants, derived once from the parameters."""

    #: number of pistons N, -
    n: int
    #: phase of each piston, 2 pi i / N, rad
    phases: tuple[float, ...]
    #: piston area A_p, m^2
    area_m2: float
    #: pitch radius r, m
    r: float
    #: tan of the largest swash angle, -
    tan_max: float
    #: clearance volume per cylinder, m^3
    vc: float
    #: the top dead centre stays at the valve plate for every angle (``pivot: fixed_tdc``)
    fixed_tdc: bool
    #: constants of p v^gamma = C: gamma, - and C, Pa (m^3/kg)^gamma
    gamma: float
    C: float
    #: suction, discharge and crankcase pressure, Pa
    p_l: float
    p_r: float
    p_cc: float
    #: mass of one piston with its slippers, kg
    piston_mass_kg: float
    #: slipper friction coefficient mu_f, -
    friction_coefficient: float
    #: Gauss-Legendre points of the friction mean: (position in [0, 1] of the sweep, weight summing to 1)
    quad: tuple[tuple[float, float], ...]

    #: specific volume of the vapour at suction and at discharge pressure, m^3/kg (derived)
    v_l: float = field(init=False)
    v_r: float = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "v_l", (self.C / self.p_l) ** (1.0 / self.gamma))
        object.__setattr__(self, "v_r", (self.C / self.p_r) ** (1.0 / self.gamma))

    def at_valves(self, p_l: float, p_r: float) -> Cylinders:
        """This bank with its valves at ``p_l``, ``p_r``: ``dataclasses.replace(self, p_l=p_l, p_r=p_r)``.

        Written out (the fields copied, the two specific volumes derived as in ``__post_init__``):
        the mil step needs a bank at new valve pressures nearly every 20 us step, and
        ``dataclasses.replace`` costs about as much as the rest of the compressor's step.
        """
        new = object.__new__(Cylinders)
        fields = new.__dict__
        fields.update(self.__dict__)
        fields["p_l"] = p_l
        fields["p_r"] = p_r
        fields["v_l"] = (self.C / p_l) ** (1.0 / self.gamma)
        fields["v_r"] = (self.C / p_r) ** (1.0 / self.gamma)
        return new

    def stroke_volume(self, tan_a: float) -> tuple[float, float]:
        """``(V_off, k)`` of ``V_i = V_off + k cos(psi_i)`` at a swash angle of tangent ``tan_a``, m^3."""
        k = self.area_m2 * self.r * tan_a
        if self.fixed_tdc:
            return self.vc + k, k
        return self.vc + self.area_m2 * self.r * self.tan_max, k


class Sweep(NamedTuple):
    """The cylinders after a sweep of the shaft."""

    #: trapped mass per cylinder at the end of the sweep, kg
    mass_kg: tuple[float, ...]
    #: shaft torque: the mean over the sweep (hil) or the value at its start (mil), Nm
    torque_nm: float
    #: mass that left through the discharge valves during the sweep, kg
    discharged_kg: float
    #: work the pistons did on the gas over the sweep, crankcase side included: ``-sum int (p - p_cc) dV``, J
    indicated_j: float


class Stretch(NamedTuple):
    """One stretch of monotonic volume."""

    #: trapped mass at the end, kg
    mass_kg: float
    #: work done on the piston, int p dV, J
    work_j: float
    #: mass pushed out through the discharge valve, kg
    discharged_kg: float


def gauss_legendre(n: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Nodes (ascending) and weights of the ``n``-point Gauss-Legendre rule on ``[-1, 1]``.

    Newton's method on the Legendre polynomial P_n from the estimate ``cos(pi (i + 3/4) / (n + 1/2))`` of
    each root, the weights ``2 / ((1 - x^2) P_n'(x)^2)``: numpy's ``polynomial.legendre.leggauss`` to
    5e-16 for ``n <= 8`` (``tests/devices/test_compressor_kernels.py``).  Written here so that building a
    compressor does not import numpy: a replay's or the daemon's start-up uses none (docs/speed.md).
    """
    nodes: list[float] = []
    weights: list[float] = []
    for i in range(n):
        x = -math.cos(math.pi * (i + 0.75) / (n + 0.5))
        dp = 1.0
        for _ in range(100):
            p0, p1 = 1.0, x
            for k in range(2, n + 1):
                p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
            dp = n * (p0 - x * p1) / (1.0 - x * x)  # P_n'(x) from P_n and P_{n-1}
            dx = p1 / dp
            x -= dx
            if abs(dx) <= 1e-16:
                break
        nodes.append(x)
        weights.append(2.0 / ((1.0 - x * x) * dp * dp))
    # symmetric about 0 and the weights summing to 2, as numpy's rule is made
    xs = tuple(0.5 * (nodes[i] - nodes[n - 1 - i]) for i in range(n))
    ws = [0.5 * (weights[i] + weights[n - 1 - i]) for i in range(n)]
    total = sum(ws)
    return xs, tuple(w * 2.0 / total for w in ws)


def polytrope_work(cyl: Cylinders, m: float, va: float, ve: float) -> float:
    """``int p dV`` from ``va`` to ``ve`` along ``p = C (V/m)^-gamma`` with the mass ``m`` shut in, J."""
    if ve == va:
        return 0.0
    x = math.log(ve / va)
    omg = 1.0 - cyl.gamma
    pv = cyl.C * (va / m) ** (-cyl.gamma) * va
    return pv * (math.expm1(omg * x) / omg if abs(omg) > 1e-9 else x)


def on_valve_limits(cyl: Cylinders, m: float, v: float) -> float:
    """The trapped mass the valves allow at volume ``v``: ``clip(m, v / v_l, v / v_r)``, kg."""
    return min(max(m, v / cyl.v_l), v / cyl.v_r)


def pressure(cyl: Cylinders, m: float, v: float) -> float:
    """Cylinder pressure at volume ``v`` with the mass ``m`` of the stretch, valves included, Pa."""
    return min(max(cyl.C * (v / m) ** (-cyl.gamma), cyl.p_l), cyl.p_r)


def stretch(cyl: Cylinders, m: float, va: float, vb: float, compressing: bool) -> Stretch:
    """Shut polytrope from ``va`` until the valve ahead opens, then the valve's pressure to ``vb``.

    ``m`` is the trapped mass at ``va`` (already on the valve limits there).
    """
    if compressing:
        v_open = m * cyl.v_r  # the discharge valve opens at this volume
        if vb >= v_open:
            return Stretch(m, polytrope_work(cyl, m, va, vb), 0.0)
        ve = min(v_open, va)
        m_end = vb / cyl.v_r
        return Stretch(m_end, polytrope_work(cyl, m, va, ve) + cyl.p_r * (vb - ve), m - m_end)
    v_open = m * cyl.v_l  # the suction valve opens at this volume
    if vb <= v_open:
        return Stretch(m, polytrope_work(cyl, m, va, vb), 0.0)
    ve = max(v_open, va)
    return Stretch(vb / cyl.v_l, polytrope_work(cyl, m, va, ve) + cyl.p_l * (vb - ve), 0.0)


def dead_centre_ahead(psi: float) -> tuple[bool, float]:
    """Whether a cylinder at phase ``psi`` is compressing, and the angle to its next dead centre, (0, pi]."""
    pm = psi % TWO_PI
    if pm < PI:
        return True, PI - pm
    return False, TWO_PI - pm


class _Cylinder(NamedTuple):
    """One cylinder's sweep: the two stretches either side of a dead centre (the second may be empty)."""

    #: mass at the start of each stretch, kg
    m_first: float
    m_second: float
    #: angle from the start of the sweep to the dead centre (beyond the sweep if there is none), rad
    dist: float
    #: the outcome of the whole sweep
    end: Stretch


def sweep_cylinder(cyl: Cylinders, m: float, psi: float, dtheta: float, v_off: float, k: float) -> _Cylinder:
    """One cylinder from phase ``psi`` over ``dtheta`` (at most one dead centre on the way).

    ``v_off``, ``k``: the bank's :meth:`Cylinders.stroke_volume` at the swash angle.
    """
    va = v_off + k * math.cos(psi)
    vb = v_off + k * math.cos(psi + dtheta)
    m = on_valve_limits(cyl, m, va)
    compressing, dist = dead_centre_ahead(psi)
    if dtheta <= dist:
        return _Cylinder(m, m, dist, stretch(cyl, m, va, vb, compressing))
    vx = v_off - k if compressing else v_off + k
    first = stretch(cyl, m, va, vx, compressing)
    second = stretch(cyl, first.mass_kg, vx, vb, not compressing)
    total = Stretch(second.mass_kg, first.work_j + second.work_j, first.discharged_kg + second.discharged_kg)
    return _Cylinder(m, first.mass_kg, dist, total)


def axial_force(cyl: Cylinders, p: float, rt: float, psi: float, w: float, wdot: float) -> float:
    """Force ``Q = A_p (p - p_cc) - m_p s''`` the piston puts on the plate at phase ``psi``, N."""
    inertia = cyl.piston_mass_kg * rt * (w * w * math.cos(psi) + wdot * math.sin(psi))
    return cyl.area_m2 * (p - cyl.p_cc) + inertia


def friction_factor(cyl: Cylinders, alpha: float, w: float) -> float:
    """``mu_f r / cos(alpha)`` of the slipper friction ``T_f = mu_f r / cos(alpha) sum |Q_i|`` (0 at rest), m."""
    return cyl.friction_coefficient * cyl.r / math.cos(alpha) if w > 0.0 else 0.0


def mean_inertia_torque(cyl: Cylinders, theta: float, dtheta: float, rt: float, w: float, wdot: float) -> float:
    """Mean over the sweep of the piston inertia torque ``m_p (r tan a)^2 sum (w^2 sin cos + w' sin^2)(psi_i)``, Nm."""
    sin_cos = 0.0  # sum of the means of sin(psi) cos(psi) = sin(2 psi) / 2
    sin_sq = 0.0  # sum of the means of sin^2(psi) = (1 - cos(2 psi)) / 2
    for phi in cyl.phases:
        a = 2.0 * (theta - phi)
        b = a + 2.0 * dtheta
        sin_cos += (math.cos(a) - math.cos(b)) / (4.0 * dtheta)
        sin_sq += 0.5 - (math.sin(b) - math.sin(a)) / (4.0 * dtheta)
    return cyl.piston_mass_kg * rt * rt * (w * w * sin_cos + wdot * sin_sq)


def sweep_mean(
    cyl: Cylinders, theta: float, dtheta: float, mass: tuple[float, ...], alpha: float, w: float, wdot: float
) -> Sweep:
    """The cylinders over ``dtheta`` in ``(0, MAX_SWEEP_RAD]``, with the torque's mean over the sweep (hil).

    Mean torque = (crankcase work - gas work) / dtheta + piston inertia + slipper
    friction, the friction's ``|Q|`` at the Gauss points of the sweep with the
    pressure of the stretch each point lies on.
    """
    tan_a = math.tan(alpha)
    rt = cyl.r * tan_a
    v_off, k = cyl.stroke_volume(tan_a)
    fr = friction_factor(cyl, alpha, w)
    new_mass = []
    work = back = fric = discharged = 0.0
    for phi, m in zip(cyl.phases, mass):
        psi = theta - phi
        one = sweep_cylinder(cyl, m, psi, dtheta, v_off, k)
        new_mass.append(one.end.mass_kg)
        work += one.end.work_j
        discharged += one.end.discharged_kg
        back += cyl.p_cc * k * (math.cos(psi + dtheta) - math.cos(psi))
        if fr > 0.0:
            for xi, weight in cyl.quad:
                ang = xi * dtheta
                mq = one.m_first if ang <= one.dist else one.m_second
                p = pressure(cyl, mq, v_off + k * math.cos(psi + ang))
                fric += weight * abs(axial_force(cyl, p, rt, psi + ang, w, wdot))
    inertia = mean_inertia_torque(cyl, theta, dtheta, rt, w, wdot)
    return Sweep(tuple(new_mass), (back - work) / dtheta + inertia + fr * fric, discharged, back - work)


def sweep_instant(
    cyl: Cylinders, theta: float, dtheta: float, mass: tuple[float, ...], alpha: float, w: float, wdot: float
) -> Sweep:
    """The cylinders over ``dtheta`` (any length below pi), with the torque at ``theta`` (mil, a shaft at rest)."""
    tan_a = math.tan(alpha)
    rt = cyl.r * tan_a
    v_off, k = cyl.stroke_volume(tan_a)
    fr = friction_factor(cyl, alpha, w)
    new_mass = []
    torque = fric = discharged = indicated = 0.0
    for phi, m in zip(cyl.phases, mass):
        psi = theta - phi
        va = v_off + k * math.cos(psi)
        m_a = on_valve_limits(cyl, m, va)
        q = axial_force(cyl, pressure(cyl, m_a, va), rt, psi, w, wdot)
        torque += q * rt * math.sin(psi)
        fric += abs(q)
        if dtheta == 0.0:  # a shaft at rest moves no gas: the trapped mass stays where the valves hold it
            new_mass.append(m_a)
            continue
        one = sweep_cylinder(cyl, m, psi, dtheta, v_off, k)
        new_mass.append(one.end.mass_kg)
        discharged += one.end.discharged_kg
        indicated += cyl.p_cc * k * (math.cos(psi + dtheta) - math.cos(psi)) - one.end.work_j
    return Sweep(tuple(new_mass), torque + fr * fric, discharged, indicated)


def sweep(
    cyl: Cylinders, theta: float, dtheta: float, mass: tuple[float, ...], alpha: float, w: float, wdot: float,
    average: bool,
) -> Sweep:
    """Advance the cylinders from ``theta`` by ``dtheta`` at swash angle ``alpha``.

    The torque is the mean over the swept angle when ``average`` (a sweep
    longer than :data:`MAX_SWEEP_RAD` is cut into equal passes), else the
    instantaneous value at ``theta``.  ``w``, ``wdot``: shaft speed and
    acceleration (piston inertia and friction direction).
    """
    if not (average and dtheta > 1e-12):
        return sweep_instant(cyl, theta, dtheta, mass, alpha, w, wdot)
    passes = math.ceil(dtheta / MAX_SWEEP_RAD)
    d = dtheta / passes
    torque = discharged = indicated = 0.0
    for i in range(passes):
        mass, t_i, d_i, e_i = sweep_mean(cyl, theta + i * d, d, mass, alpha, w, wdot)
        torque += t_i
        discharged += d_i
        indicated += e_i
    return Sweep(mass, torque / passes, discharged, indicated)
