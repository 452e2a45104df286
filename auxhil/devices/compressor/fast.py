"""The compressor kernels written out: :func:`.kernel.sweep_mean` (hil) at a third of its cost, and
:func:`.kernel.sweep_instant` (mil) at less than half.

Why it exists: one mean sweep of the shipped bank (7 pistons, 2 Gauss points,
0.6 stroke, 0.5 rad) costs 26.0 us with the readable kernel and 8.4 us with
this one (timeit, best of 5, quiet machine); in the hil plant
(``benchmarks/compressor_bench.py``) the readable kernel made the compressor
step 38.5 us against 12.4 us, which alone would make the daemon's frame compute
(``auxhil bench``) about 1.5x slower and the offline goals (hil simulate >= 30x
real time) out of reach.  It is tested equal to the readable kernel (rtol 1e-12)
over the operating range in ``tests/devices/test_compressor_kernels.py``.

What it does differently, none of it physics:

* the volumes at ``psi + dtheta`` and at the Gauss points come from
  ``cos``/``sin(psi)`` by the angle-sum identity, the offsets' cos/sin cached
  per ``dtheta`` (one entry: a steady speed reuses it every frame);
* a stretch starting with its valve open is the valve pressure all along (no
  polytrope evaluated); at a Gauss point the valve's pressure applies beyond
  the volume at which that valve opens (the same as clipping the mass);
* the inertia torque is averaged with ``sum exp(-2 j phi_i)``, which is ``n``
  for one or two pistons and zero for three or more; ``sum p_cc dV`` is
  exactly zero for two or more equally spaced pistons;
* the constants are read from tuples, one unpacking per call;
* new valve pressures (nearly every frame with the valve losses) change two
  forces per Gauss point, taken with the frame's points: the per-``dtheta``
  cache stays valid (the compressor's hil step 23.4 -> 19.8 us in
  ``benchmarks/compressor_bench.py`` on a loaded machine, 12.5 us before the
  valve losses and blow-by existed).

:func:`sweep_instant` is the same for :func:`.kernel.sweep_instant` (the mil
step, and a hil shaft at rest).
"""

from __future__ import annotations

import math
from math import cos, expm1, log, sin
from typing import Final

from mypy_extensions import mypyc_attr

from auxhil.devices.compressor.kernel import PI, TWO_PI, Cylinders, Sweep

#: ``tuple.__new__``: builds a NamedTuple without its generated ``__new__`` (a Python call)
_new_tuple: Final = tuple.__new__
#: a stretch whose valve opens within this relative volume of its start starts with the valve
#: open (the trapped mass is on its valve limit to rounding; the polytrope between is ~1e-24 J)
_OPEN_LO: Final = 1.0 - 1e-12
_OPEN_HI: Final = 1.0 + 1e-12

#: a Gauss point of one frame: (angle from the sweep's start, k cos(ang), k sin(ang), the weighted
#: inertia force's cos(psi) and sin(psi) coefficients, weighted A_p (p_l - p_cc), A_p (p_r - p_cc),
#: A_p C and A_p p_cc)
_Point = tuple[float, float, float, float, float, float, float, float, float]
#: one cylinder's share of a sweep: (mass after, int p dV, weighted sum |Q| at the points, discharged)
_Share = tuple[float, float, float, float]
#: the per-frame constants of the cylinder functions:
#: (C, -gamma, 1 - gamma, polytropic, v_l, v_r, p_l, p_r, v_r / v_l, v_l / v_r, V_off, k, k cos dtheta, k sin dtheta)
_Gas = tuple[float, float, float, bool, float, float, float, float, float, float, float, float, float, float]


#: a Gauss point of the friction mean at a sweep of dtheta: (angle from the sweep's start, rad; its cos and
#: sin; weight (the weights sum to 1); w A_p, so that the force of an open valve is w A_p (p_valve - p_cc),
#: m^2; w A_p C, so that the force of a shut cylinder is qc (V/m)^-gamma - qcc, N (m^3/kg)^gamma; w A_p p_cc,
#: N).  Positional like :data:`_Point`: built at nearly every frame, where building NamedTuples by
#: ``tuple.__new__`` was 2.6 % of the compiled plant step (callgrind, ``benchmarks/instructions.py``)
_QuadPoint = tuple[float, float, float, float, float, float, float]
#: what a mean sweep over dtheta needs that depends on dtheta alone: (cos dtheta, sin dtheta, the friction's
#: Gauss points, the real and imaginary part of the mean of exp(2 j u) over u in [0, dtheta])
_FrameConstants = tuple[float, float, tuple[_QuadPoint, ...], float, float]


def _sweep_cylinders(
    g: _Gas, theta: float, dtheta: float, phases: tuple[float, ...], mass: tuple[float, ...], pts: list[_Point]
) -> tuple[list[float], float, float, float]:
    """Every cylinder's share of the sweep: (masses after, sum int p dV, weighted sum |Q|, discharged).

    A cylinder that stays short of its dead centre (nearly all of them) is handled here, inline (one
    call per sweep instead of one per cylinder: the hil plant's step 1.2 % fewer instructions, callgrind,
    ``benchmarks/instructions.py``); one that passes it inside the sweep by :func:`_through_tdc` or
    :func:`_through_bdc`.
    """
    C, ng, omg, polytropic, v_l, v_r, p_l, p_r, r_rl, r_lr, v_off, k, kcd, ksd = g
    cross_c = PI - dtheta  # a compressing cylinder past this phase reaches the top dead centre
    cross_e = TWO_PI - dtheta  # an expanding one past this phase the bottom dead centre
    new_mass: list[float] = []
    append = new_mass.append
    work = fric = discharged = 0.0
    for phi, m in zip(phases, mass):
        psi = theta - phi
        pm = psi % TWO_PI
        ca = cos(psi)
        sa = sin(psi)
        if cross_c < pm < PI:
            m2, dw, df, dd = _through_tdc(g, m, ca, sa, PI - pm, pts)
        elif pm > cross_e:  # expanding (cross_e > pi > pm otherwise: dtheta < pi)
            m2, dw, df, dd = _through_bdc(g, m, ca, sa, PI - (pm - PI), pts)
        else:
            va = v_off + k * ca
            vb = v_off + ca * kcd - sa * ksd  # v_off + k cos(psi + dtheta)
            df = dd = 0.0  # summed per cylinder, then over the bank
            if pm < PI:  # compressing, short of the top dead centre
                vsw = m * v_r  # volume at which the discharge valve opens
                if vsw >= va * _OPEN_LO:  # open from the start (m on its limit V / v_r): p = p_r all along
                    hi = va / v_r
                    m2 = vb / v_r
                    for _, _, _, al, be, _, qr, _, _ in pts:
                        df += abs(qr + ca * al + sa * be)
                    fric += df
                    work += p_r * (vb - va)
                    discharged += (m if m < hi else hi) - m2
                    append(m2)
                    continue
                if vsw < va * r_rl:  # less than the suction limit V / v_l: up to it
                    m = va / v_l
                    vsw = m * v_r
                if vb < vsw:  # the discharge valve opens inside the sweep
                    x = log(vsw / va)
                    m2 = vb / v_r
                    dw = p_r * (vb - vsw)
                    dd = m - m2
                else:
                    x = log(vb / va)
                    m2 = m
                    dw = 0.0
                dw += C * math.pow(va / m, ng) * va * (expm1(omg * x) / omg if polytropic else x)
                for _, kc, ks, al, be, _, qr, qc, qcc in pts:
                    vq = v_off + ca * kc - sa * ks
                    fq = qr if vq <= vsw else qc * math.pow(vq / m, ng) - qcc
                    df += abs(fq + ca * al + sa * be)
            else:  # expanding, short of the bottom dead centre
                vsw = m * v_l  # volume at which the suction valve opens
                if vsw <= va * _OPEN_HI:  # open from the start (m on its limit V / v_l): p = p_l all along
                    for _, _, _, al, be, ql, _, _, _ in pts:
                        df += abs(ql + ca * al + sa * be)
                    fric += df
                    work += p_l * (vb - va)
                    append(vb / v_l)
                    continue
                if vsw > va * r_lr:  # more than the discharge limit V / v_r: down to it
                    m = va / v_r
                    vsw = m * v_l
                if vb > vsw:  # the suction valve opens inside the sweep
                    x = log(vsw / va)
                    m2 = vb / v_l
                    dw = p_l * (vb - vsw)
                else:
                    x = log(vb / va)
                    m2 = m
                    dw = 0.0
                dw += C * math.pow(va / m, ng) * va * (expm1(omg * x) / omg if polytropic else x)
                for _, kc, ks, al, be, ql, _, qc, qcc in pts:
                    vq = v_off + ca * kc - sa * ks
                    fq = ql if vq >= vsw else qc * math.pow(vq / m, ng) - qcc
                    df += abs(fq + ca * al + sa * be)
        append(m2)
        work += dw
        fric += df
        discharged += dd
    return new_mass, work, fric, discharged


def _two_stretches(
    g: _Gas, m: float, m1: float, va: float, ve: float, vx: float, ve2: float, dist: float,
    ca: float, sa: float, pts: list[_Point],
) -> tuple[float, float]:
    """Polytrope work of the shut parts ``va -> ve`` (mass m) and ``vx -> ve2`` (mass m1) either side
    of a dead centre ``dist`` into the sweep, and the friction's weighted ``sum |Q|``."""
    C, ng, omg, polytropic, v_l, v_r, _, _, _, _, v_off, _, _, _ = g
    work = fric = 0.0
    if ve != va:
        x = log(ve / va)
        work += C * math.pow(va / m, ng) * va * (expm1(omg * x) / omg if polytropic else x)
    if ve2 != vx:
        x = log(ve2 / vx)
        work += C * math.pow(vx / m1, ng) * vx * (expm1(omg * x) / omg if polytropic else x)
    for ang, kc, ks, al, be, ql, qr, qc, qcc in pts:
        vq = v_off + ca * kc - sa * ks
        mq = m if ang <= dist else m1
        if vq >= mq * v_l:
            fq = ql
        elif vq <= mq * v_r:
            fq = qr
        else:
            fq = qc * math.pow(vq / mq, ng) - qcc
        fric += abs(fq + ca * al + sa * be)
    return work, fric


def _through_tdc(g: _Gas, m: float, ca: float, sa: float, dist: float, pts: list[_Point]) -> _Share:
    """A compressing cylinder that passes the top dead centre ``dist`` into the sweep, then re-expands."""
    _, _, _, _, v_l, v_r, p_l, p_r, _, _, v_off, k, kcd, ksd = g
    va = v_off + k * ca
    vb = v_off + ca * kcd - sa * ksd
    lo = va / v_l
    hi = va / v_r
    m = lo if m < lo else (hi if m > hi else m)
    vx = v_off - k
    vs1 = m * v_r  # discharge valve opens
    if vx < vs1:
        ve = vs1 if vs1 < va else va
        m1 = vx / v_r
        work = p_r * (vx - ve)
        disc = m - m1
    else:
        ve = vx
        m1 = m
        work = disc = 0.0
    vs2 = m1 * v_l  # suction valve opens
    if vb > vs2:
        ve2 = vs2 if vs2 > vx else vx
        m2 = vb / v_l
        work += p_l * (vb - ve2)
    else:
        ve2 = vb
        m2 = m1
    shut, fric = _two_stretches(g, m, m1, va, ve, vx, ve2, dist, ca, sa, pts)
    return m2, work + shut, fric, disc


def _through_bdc(g: _Gas, m: float, ca: float, sa: float, dist: float, pts: list[_Point]) -> _Share:
    """An expanding cylinder that passes the bottom dead centre ``dist`` into the sweep, then compresses."""
    _, _, _, _, v_l, v_r, p_l, p_r, _, _, v_off, k, kcd, ksd = g
    va = v_off + k * ca
    vb = v_off + ca * kcd - sa * ksd
    lo = va / v_l
    hi = va / v_r
    m = lo if m < lo else (hi if m > hi else m)
    vx = v_off + k
    vs1 = m * v_l  # suction valve opens
    if vx > vs1:
        ve = vs1 if vs1 > va else va
        m1 = vx / v_l
        work = p_l * (vx - ve)
    else:
        ve = vx
        m1 = m
        work = 0.0
    vs2 = m1 * v_r  # discharge valve opens
    if vb < vs2:
        ve2 = vs2 if vs2 < vx else vx
        m2 = vb / v_r
        work += p_r * (vb - ve2)
        disc = m1 - m2
    else:
        ve2 = vb
        m2 = m1
        disc = 0.0
    shut, fric = _two_stretches(g, m, m1, va, ve, vx, ve2, dist, ca, sa, pts)
    return m2, work + shut, fric, disc


@mypyc_attr(allow_interpreted_subclasses=True)
class FastMeanKernel:
    """:func:`.kernel.sweep_mean` of one cylinder bank, written out; call it as that function without ``cyl``."""

    def __init__(self, cyl: Cylinders) -> None:
        self.cyl = cyl
        #: sum over cylinders of exp(-2 j phi_i): the inertia torque's second harmonic; it is
        #: real and exactly n for n = 1, 2 and vanishes for n >= 3 equally spaced pistons
        s2 = float(cyl.n) if cyl.n <= 2 else 0.0
        ar = cyl.area_m2 * cyl.r
        #: the bank's constants the sweep reads, one unpacking per call
        self._bank = (
            cyl.r, ar, cyl.vc, cyl.fixed_tdc, cyl.vc + ar * cyl.tan_max, cyl.piston_mass_kg,
            cyl.friction_coefficient * cyl.r, cyl.phases, cyl.n, s2, cyl.p_cc,
        )
        self._valves = (math.nan, math.nan)
        #: the specific volumes at the valve pressures, m^3/kg
        self.v_l = cyl.v_l
        self.v_r = cyl.v_r
        #: per Gauss point: position xi in [0, 1] of the sweep, weight, w A_p, w A_p C and w A_p p_cc
        #: (what does not depend on the valve pressures)
        self._quad_consts = tuple(
            (xi, wq, wq * cyl.area_m2, wq * cyl.area_m2 * cyl.C, wq * cyl.area_m2 * cyl.p_cc) for xi, wq in cyl.quad
        )
        #: (dtheta, constants of a mean sweep over dtheta): the last frame's, the next one's at a
        #: steady speed (the valve pressures are not part of it: they change nearly every frame)
        self._frame_cache: tuple[float, _FrameConstants] = (math.nan, (1.0, 0.0, (), 0.0, 0.0))
        self.set_valve_pressures(cyl.p_l, cyl.p_r)

    def set_valve_pressures(self, p_l: float, p_r: float) -> None:
        """Pressures the suction and discharge valves hold the cylinders to from now on, Pa.

        :func:`.kernel.sweep_mean` on ``dataclasses.replace(cyl, p_l=p_l, p_r=p_r)``: the
        valve pressure losses move them off the line pressures (2 powers, only when they change).
        """
        if (p_l, p_r) == self._valves:
            return
        self._valves = (p_l, p_r)
        cyl = self.cyl
        g = cyl.gamma
        v_l = self.v_l = math.pow(cyl.C / p_l, 1.0 / g)
        v_r = self.v_r = math.pow(cyl.C / p_r, 1.0 / g)
        omg = 1.0 - g
        #: the gas constants of :data:`_Gas` (without the per-frame V_off, k)
        self._gas = (cyl.C, -g, omg, abs(omg) > 1e-9, v_l, v_r, p_l, p_r, v_r / v_l, v_l / v_r)
        #: p_l - p_cc, p_r - p_cc: the Gauss points' pressure forces per w A_p on an open valve, Pa
        self._dp = (p_l - cyl.p_cc, p_r - cyl.p_cc)

    def _frame_constants(self, dtheta: float) -> _FrameConstants:
        """What a mean sweep over ``dtheta`` needs that depends on ``dtheta`` alone (2 + 2 K libm calls)."""
        cd = cos(dtheta)
        sd = sin(dtheta)
        points: list[_QuadPoint] = []
        for xi, wq, wa, qc, qcc in self._quad_consts:
            ang = xi * dtheta
            points.append((ang, cos(ang), sin(ang), wq, wa, qc, qcc))
        # mean over the sweep of exp(2 j u), u in [0, dtheta]: (exp(2 j dtheta) - 1) / (2 j dtheta)
        # = (sin(2 dtheta) + j (1 - cos(2 dtheta))) / (2 dtheta) = (sin cos + j sin^2)(dtheta) / dtheta
        return (cd, sd, tuple(points), sd * cd / dtheta, sd * sd / dtheta)

    def __call__(
        self, theta: float, dtheta: float, mass: tuple[float, ...], alpha: float, w: float, wdot: float
    ) -> Sweep:
        r, ar, vc, fixed_tdc, v_off_centre, m_p, mu_r, phases, n, s2, p_cc = self._bank
        cached = self._frame_cache
        if cached[0] != dtheta:
            cached = (dtheta, self._frame_constants(dtheta))
            self._frame_cache = cached
        cd, sd, quad, e_re, e_im = cached[1]
        tan_a = math.tan(alpha)
        rt = r * tan_a
        k = ar * tan_a
        v_off = vc + k if fixed_tdc else v_off_centre
        mp_rt = m_p * rt
        if w > 0.0:
            fr = mu_r / cos(alpha)
            # the frame's Gauss points (:data:`_Point`) for the stroke k and the inertia coefficients
            # a = m_p r tan w^2, b = m_p r tan w': the volume v_off + cos(psi) k c - sin(psi) k s and
            # the weighted inertia force cos(psi) al + sin(psi) be at psi + ang
            a = mp_rt * w * w
            b = mp_rt * wdot
            dl, dr = self._dp
            pts = [
                (ang, k * c, k * s, wq * (a * c + b * s), wq * (b * c - a * s), wa * dl, wa * dr, qc, qcc)
                for ang, c, s, wq, wa, qc, qcc in quad
            ]
        else:
            fr = 0.0
            pts = []
        g: _Gas = (*self._gas, v_off, k, k * cd, k * sd)
        new_mass, work, fric, discharged = _sweep_cylinders(g, theta, dtheta, phases, mass, pts)
        # the inertia torque m_p r^2 tan^2(a) sum(w^2 sin psi cos psi + w' sin^2 psi) averaged in closed form
        mp_rt2 = mp_rt * rt
        if s2:
            # mean over the sweep of sum exp(2 j psi_i) = s2 exp(2 j theta) (e_re + j e_im)
            c2 = cos(2.0 * theta)
            s2t = sin(2.0 * theta)
            h_re = s2 * (c2 * e_re - s2t * e_im)
            h_im = s2 * (c2 * e_im + s2t * e_re)
            inertia = mp_rt2 * (0.5 * w * w * h_im + wdot * (0.5 * n - 0.5 * h_re))
        else:
            inertia = mp_rt2 * (wdot * 0.5 * n)
        back = p_cc * k * (cos(theta + dtheta) - cos(theta)) if n == 1 else 0.0
        gas = back - work
        return _new_tuple(Sweep, (tuple(new_mass), gas / dtheta + inertia + fr * fric, discharged, gas))


def _stretch(g: _Gas, m: float, va: float, vb: float, compressing: bool) -> tuple[float, float, float]:
    """:func:`.kernel.stretch` with :func:`.kernel.polytrope_work` written out: (mass after, int p dV, discharged)."""
    C, ng, omg, polytropic, v_l, v_r, p_l, p_r = g[:8]
    if compressing:
        v_open = m * v_r  # the discharge valve opens at this volume
        if vb >= v_open:
            ve = vb
            m_end = m
            valve = gone = 0.0
        else:
            ve = va if va < v_open else v_open  # min(v_open, va)
            m_end = vb / v_r
            valve = p_r * (vb - ve)
            gone = m - m_end
    else:
        v_open = m * v_l  # the suction valve opens at this volume
        if vb <= v_open:
            ve = vb
            m_end = m
            valve = gone = 0.0
        else:
            ve = va if va > v_open else v_open  # max(v_open, va)
            m_end = vb / v_l
            valve = p_l * (vb - ve)
            gone = 0.0
    if ve == va:
        return m_end, 0.0 + valve, gone
    x = log(ve / va)
    work = C * math.pow(va / m, ng) * va * (expm1(omg * x) / omg if polytropic else x)
    return m_end, work + valve, gone


def sweep_instant(
    cyl: Cylinders, theta: float, dtheta: float, mass: tuple[float, ...], alpha: float, w: float, wdot: float
) -> Sweep:
    """:func:`.kernel.sweep_instant` (the mil step's sweep) written out, operation for operation.

    Why it exists: the mil compressor steps every 20 us; the readable kernel's ten small calls per
    piston (valve limits, pressure, axial force, dead centre, stretches, polytropes and the
    NamedTuples between them) made it 42 % of the mil plant's step (cProfile, 10 000 steps).  Here
    one call per stretch remains: 2.3x faster (timeit, best of 7, a 0.006 rad sweep of the shipped
    bank: 78.8 against 33.6 us on a loaded 2-core machine; 2.1x for a shaft at rest), the mil plant
    step 1.4x faster with it.  The same expressions in the same order: equal to the readable kernel
    to the last bit (``tests/devices/test_compressor_kernels.py``, rtol 1e-12 asserted).
    """
    C, gamma, v_l, v_r, p_l, p_r, p_cc = cyl.C, cyl.gamma, cyl.v_l, cyl.v_r, cyl.p_l, cyl.p_r, cyl.p_cc
    omg = 1.0 - gamma
    g: _Gas = (C, -gamma, omg, abs(omg) > 1e-9, v_l, v_r, p_l, p_r, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    tan_a = math.tan(alpha)
    rt = cyl.r * tan_a
    k = cyl.area_m2 * cyl.r * tan_a
    v_off = cyl.vc + k if cyl.fixed_tdc else cyl.vc + cyl.area_m2 * cyl.r * cyl.tan_max  # stroke_volume
    fr = cyl.friction_coefficient * cyl.r / cos(alpha) if w > 0.0 else 0.0  # friction_factor
    area, mp_rt, ng = cyl.area_m2, cyl.piston_mass_kg * rt, -gamma
    new_mass = []
    torque = fric = discharged = indicated = 0.0
    for phi, m in zip(cyl.phases, mass):
        psi = theta - phi
        ca = cos(psi)
        sa = sin(psi)
        va = v_off + k * ca
        lo = va / v_l
        hi = va / v_r
        m = lo if lo > m else m  # on_valve_limits: min(max(m, lo), hi), NaN as the builtins
        m = hi if hi < m else m
        p = C * math.pow(va / m, ng)  # pressure
        p = p_l if p_l > p else p
        p = p_r if p_r < p else p
        q = area * (p - p_cc) + mp_rt * (w * w * ca + wdot * sa)  # axial_force
        torque += q * rt * sa
        fric += abs(q)
        if dtheta == 0.0:  # a shaft at rest moves no gas: the trapped mass stays where the valves hold it
            new_mass.append(m)
            continue
        cb = cos(psi + dtheta)
        vb = v_off + k * cb
        pm = psi % TWO_PI  # dead_centre_ahead
        compressing = pm < PI
        if dtheta <= (PI - pm if compressing else TWO_PI - pm):
            m2, work, gone = _stretch(g, m, va, vb, compressing)
        else:
            vx = v_off - k if compressing else v_off + k
            m1, w1, d1 = _stretch(g, m, va, vx, compressing)
            m2, w2, d2 = _stretch(g, m1, vx, vb, not compressing)
            work = w1 + w2
            gone = d1 + d2
        new_mass.append(m2)
        discharged += gone
        indicated += p_cc * k * (cb - ca) - work
    return _new_tuple(Sweep, (tuple(new_mass), torque + fr * fric, discharged, indicated))
