"""The stator and its diode bridge, in-cycle: three Y-connected phases stepped through the bridge's events.

Each phase ``L di_k/dt = e_k - R_s i_k - (v_k - v_n)`` with the speed voltage
``e_k = omega psi sin(theta - phi_k)``; a phase whose current is positive sits
at ``V_dc + V_d``, a negative one at ``-V_d``, a phase without current floats
until its potential forward biases a diode.  :func:`stator_step` resolves the
diode events inside a step (see :class:`EventKind`).
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Final, NamedTuple, Protocol

#: ``2.0 * math.pi`` as a literal, which the compiled build inlines where it is imported
TWO_PI: Final = 6.283185307179586
_C120 = math.cos(TWO_PI / 3.0)  # -1/2
_S120 = math.sin(TWO_PI / 3.0)  # sqrt(3)/2


class StatorStep(NamedTuple):
    """Result of one in-cycle stator step (means over the step)."""

    #: phase a current after the step, A
    i_a: float
    #: phase b current after the step, A
    i_b: float
    #: phase c current after the step, A
    i_c: float
    #: step mean of sum sin(theta - phi_k) i_k (T_em = P/2 psi times this), A
    sin_current: float
    #: step mean of the DC current out of the bridge's + terminal, A
    i_dc: float
    #: step mean of sum i_k^2 (copper loss = R_s times this), A^2
    current_sq: float


def _sines(theta: float) -> tuple[float, float, float]:
    s0 = math.sin(theta)
    c0 = math.cos(theta)
    return s0, s0 * _C120 - c0 * _S120, s0 * _C120 + c0 * _S120


def _cosines(theta: float) -> tuple[float, float, float]:
    s0 = math.sin(theta)
    c0 = math.cos(theta)
    return c0, c0 * _C120 + s0 * _S120, c0 * _C120 - s0 * _S120


def _mean_sines(theta: float, span: float, s0: tuple[float, float, float],
                s1: tuple[float, float, float]) -> tuple[float, float, float]:
    """Exact means of sin(theta - phi_k) over ``[theta, theta + span]`` (the trapezoid for tiny spans)."""
    if span < 1e-3:
        return 0.5 * (s0[0] + s1[0]), 0.5 * (s0[1] + s1[1]), 0.5 * (s0[2] + s1[2])
    c0 = _cosines(theta)
    c1 = _cosines(theta + span)
    k = 1.0 / span
    return (c0[0] - c1[0]) * k, (c0[1] - c1[1]) * k, (c0[2] - c1[2]) * k


def _topology(
    i_a: float, i_b: float, i_c: float, ea: float, eb: float, ec: float, v_up: float, v_lo: float
) -> tuple[int, int, int]:
    """Diode states (+1 upper, -1 lower, 0 blocked) of the three phases.

    A phase carrying current keeps its diode; with no current at all the
    highest and lowest phases start once the largest line EMF exceeds
    ``v_up - v_lo``; a floating third phase joins when its potential
    forward biases one of its diodes.
    """
    ma = 1 if i_a > 0.0 else (-1 if i_a < 0.0 else 0)
    mb = 1 if i_b > 0.0 else (-1 if i_b < 0.0 else 0)
    mc = 1 if i_c > 0.0 else (-1 if i_c < 0.0 else 0)
    n_on = (ma != 0) + (mb != 0) + (mc != 0)
    if n_on == 0:
        e_max = max(ea, eb, ec)
        e_min = min(ea, eb, ec)
        if e_max - e_min <= v_up - v_lo:
            return 0, 0, 0
        top = 0 if ea == e_max else (1 if eb == e_max else 2)
        bottom = 2 if ec == e_min else (1 if eb == e_min else 0)
        ma = 1 if top == 0 else (-1 if bottom == 0 else 0)
        mb = 1 if top == 1 else (-1 if bottom == 1 else 0)
        mc = 1 if top == 2 else (-1 if bottom == 2 else 0)
        n_on = 2
    if n_on == 2:
        pot = _floating_potential(ma, mb, mc, ea, eb, ec, v_up, v_lo)
        side = 1 if pot > v_up else (-1 if pot < v_lo else 0)
        if ma == 0:
            ma = side
        elif mb == 0:
            mb = side
        else:
            mc = side
    return ma, mb, mc


def _floating_potential(
    ma: int, mb: int, mc: int, ea: float, eb: float, ec: float, v_up: float, v_lo: float
) -> float:
    """Terminal potential of the one blocked phase while the other two conduct."""
    va = v_up if ma > 0 else v_lo
    vb = v_up if mb > 0 else v_lo
    vc = v_up if mc > 0 else v_lo
    if ma == 0:
        return ea + 0.5 * (vb + vc - eb - ec)
    if mb == 0:
        return eb + 0.5 * (va + vc - ea - ec)
    return ec + 0.5 * (va + vb - ea - eb)


def _segment(
    i_a: float, i_b: float, i_c: float, ma: int, mb: int, mc: int,
    sm: tuple[float, float, float],
    amp: float, v_up: float, v_lo: float, R: float, L: float, h: float,
) -> tuple[float, float, float]:
    """One step of the phase currents over ``h`` with a fixed topology.

    ``sm`` are the step means of the EMF shapes: the inductive part is
    integrated exactly, the resistive part by the trapezoidal rule.
    """
    oa = ma != 0
    ob = mb != 0
    oc = mc != 0
    n_on = oa + ob + oc
    if n_on == 0:
        return 0.0, 0.0, 0.0
    fa = amp * sm[0] - (v_up if ma > 0 else v_lo)
    fb = amp * sm[1] - (v_up if mb > 0 else v_lo)
    fc = amp * sm[2] - (v_up if mc > 0 else v_lo)
    vn = -(fa * oa + fb * ob + fc * oc) / n_on
    g = L / h
    keep = (g - 0.5 * R) / (g + 0.5 * R)
    gain = 1.0 / (g + 0.5 * R)
    na = keep * i_a + gain * (fa + vn) if oa else 0.0
    nb = keep * i_b + gain * (fb + vn) if ob else 0.0
    nc = keep * i_c + gain * (fc + vn) if oc else 0.0
    return na, nb, nc


#: ``tuple.__new__``: builds a NamedTuple without its generated ``__new__`` (a Python call per event)
_new_tuple = tuple.__new__

#: most topology events one step resolves inside itself
_MAX_SEGMENTS = 8

_Three = tuple[float, float, float]
_Modes = tuple[int, int, int]
class Topology(Protocol):
    """A bridge's diode logic other than the healthy one's (:mod:`.faultbridge`)."""

    def __call__(
        self, i_a: float, i_b: float, i_c: float, ea: float, eb: float, ec: float, v_up: float, v_lo: float
    ) -> _Modes:
        """The diode states, as :func:`_topology` gives them for the healthy bridge."""

    def allows(self, phase: int, side: int) -> bool:
        """Whether ``phase`` can conduct on ``side`` (+1 upper, -1 lower): a turn-on event onto it is kept."""

    @property
    def shorted(self) -> tuple[bool, bool, bool] | None:
        """Per phase, whether it is tied to its rail both ways (a shorted diode: its current may change sign)."""


class EventKind(Enum):
    """What ends a stretch of constant bridge topology inside a step."""

    #: a conducting phase's current reaches zero: its diode turns off
    CURRENT_ZERO = "current zero"
    #: the blocked phase's potential forward biases one of its diodes
    TURN_ON = "turn-on"
    #: no phase conducted, and the largest line EMF now exceeds the bridge's threshold
    CONDUCTION_START = "conduction start"


class _Event(NamedTuple):
    """A topology event located inside the rest of a step."""

    #: share of the rest of the step at which it happens, (0, 1)
    frac: float
    kind: EventKind
    #: the phase it concerns (0..2; -1 for a conduction start)
    phase: int


class _Bridge(NamedTuple):
    """What one stator step holds fixed: bridge levels, EMF amplitude, phase impedance."""

    #: potential of the upper rail plus a diode drop, V
    v_up: float
    #: potential of the lower rail minus a diode drop, V
    v_lo: float
    #: EMF amplitude omega_e psi, V
    amp: float
    #: phase resistance, ohm, and equivalent inductance, H
    R: float
    L: float


def secant_root(frac: float, g0: float, gf: float, g1: float) -> float:
    """One secant refinement of a root estimate ``frac`` in (0, 1) of ``g``.

    ``g0``, ``gf``, ``g1`` are ``g`` at 0, ``frac`` and 1 (``g0`` and ``g1`` of
    opposite signs): the secant is taken on the side of ``frac`` where ``g``
    changes sign.  Used for every event inside a stator step: the currents and
    the potentials follow the sinusoidal EMFs, so they are not linear in time.
    """
    if gf * g0 > 0.0:  # not reached yet: the root lies in (frac, 1)
        return frac + (1.0 - frac) * gf / (gf - g1) if g1 != gf else frac
    if gf * g0 < 0.0:  # overshot: the root lies in (0, frac)
        return frac * g0 / (g0 - gf)
    return frac


def _emfs(amp: float, s: _Three) -> _Three:
    return amp * s[0], amp * s[1], amp * s[2]


def _with_forced(modes: _Modes, forced: tuple[int, int]) -> _Modes:
    """The topology with the phase a turn-on event decided on the side it chose."""
    k, side = forced
    if k == 0:
        return side, modes[1], modes[2]
    return (modes[0], side, modes[2]) if k == 1 else (modes[0], modes[1], side)


def _turn_on_event(
    b: _Bridge, modes: _Modes, e0: _Three, e1: _Three, at: float, th: float, span: float
) -> _Event | None:
    """The blocked phase of a two-phase topology becoming forward biased before ``at`` (share of ``span``)."""
    pot0 = _floating_potential(*modes, *e0, b.v_up, b.v_lo)
    pot1 = _floating_potential(*modes, *e1, b.v_up, b.v_lo)
    k = modes.index(0)
    found = None
    for bound in (b.v_up, b.v_lo):
        if (pot0 - bound) * (pot1 - bound) < 0.0:
            f = (bound - pot0) / (pot1 - pot0)
            potf = _floating_potential(*modes, *_emfs(b.amp, _sines(th + span * f)), b.v_up, b.v_lo)
            f = secant_root(f, pot0 - bound, potf - bound, pot1 - bound)
            if f < at:
                at, found = f, _new_tuple(_Event, (f, EventKind.TURN_ON, k))
    return found


def _conduction_start_event(b: _Bridge, e0: _Three, s1: _Three, at: float, th: float, span: float) -> _Event | None:
    """All phases blocked: the largest line EMF exceeding the bridge threshold before ``at``."""
    threshold = b.v_up - b.v_lo
    d0 = max(e0) - min(e0) - threshold
    d1 = b.amp * (max(s1) - min(s1)) - threshold
    if not d1 > 0.0 >= d0:
        return None
    f = -d0 / (d1 - d0)
    sf = _sines(th + span * f)
    f = secant_root(f, d0, b.amp * (max(sf) - min(sf)) - threshold, d1)
    return _new_tuple(_Event, (f, EventKind.CONDUCTION_START, -1)) if f < at else None


def _first_event(
    b: _Bridge, cur: _Three, new: _Three, modes: _Modes, e0: _Three, s1: _Three, th: float, span: float,
    shorted: tuple[bool, bool, bool] | None = None,
) -> _Event | None:
    """The first topology event inside the rest of the step (``span`` electrical radians), if any."""
    event = None
    at = 1.0
    for k, (m, i0, i1) in enumerate(zip(modes, cur, new)):
        if m * i1 < 0.0 and i0 != 0.0 and (shorted is None or not shorted[k]):
            f = i0 / (i0 - i1)
            if f < at:
                at, event = f, _new_tuple(_Event, (f, EventKind.CURRENT_ZERO, k))
    n_on = (modes[0] != 0) + (modes[1] != 0) + (modes[2] != 0)
    if n_on == 3:
        return event
    later = None
    if n_on == 2:
        later = _turn_on_event(b, modes, e0, _emfs(b.amp, s1), at, th, span)
    elif n_on == 0:
        later = _conduction_start_event(b, e0, s1, at, th, span)
    return later or event


class _Segment(NamedTuple):
    """A stretch of constant topology, cut at its event."""

    #: its length, s
    part: float
    #: EMF shapes at its end and their means over it
    s1: _Three
    sm: _Three
    #: phase currents at its end, A
    new: _Three
    #: the phase and side the next stretch starts conducting on (a turn-on event)
    forced: tuple[int, int] | None


def _phases(cur: _Three, modes: _Modes, b: _Bridge, sm: _Three, part: float) -> _Three:
    """:func:`_segment` of the step's bridge."""
    return _segment(*cur, *modes, sm, b.amp, b.v_up, b.v_lo, b.R, b.L, part)


def _cut_at(
    b: _Bridge, event: _Event, cur: _Three, unrefined: _Three, modes: _Modes,
    s0: _Three, th: float, omega_e: float, rest: float,
) -> _Segment:
    """The stretch up to ``event``: its currents, and for a current zero the crossing refined."""
    frac = max(event.frac, 1e-9)
    part = rest * frac
    s1 = _sines(th + omega_e * part)
    sm = _mean_sines(th, omega_e * part, s0, s1)
    if event.kind is EventKind.CONDUCTION_START:
        return _new_tuple(_Segment, (part, s1, sm, (0.0, 0.0, 0.0), None))
    new = _phases(cur, modes, b, sm, part)
    if event.kind is EventKind.TURN_ON:
        pot1 = _floating_potential(*modes, *_emfs(b.amp, s1), b.v_up, b.v_lo)
        return _new_tuple(_Segment, (part, s1, sm, new, (event.phase, 1 if pot1 >= 0.5 * (b.v_up + b.v_lo) else -1)))
    k = event.phase
    f2 = secant_root(frac, cur[k], new[k], unrefined[k])
    if f2 != frac and 0.0 < f2 < 1.0:
        part = rest * f2
        s1 = _sines(th + omega_e * part)
        sm = _mean_sines(th, omega_e * part, s0, s1)
        new = _phases(cur, modes, b, sm, part)
    # that diode turns off exactly: the other conducting phases share the rest
    stopped = (0.0 if k == 0 else new[0], 0.0 if k == 1 else new[1], 0.0 if k == 2 else new[2])
    return _new_tuple(_Segment, (part, s1, sm, stopped, None))


def _stop_crossings(
    new: _Three, modes: _Modes, event: _Event | None, shorted: tuple[bool, bool, bool] | None = None
) -> _Three:
    """Currents that cross zero anyway (last segment) stop there; the phases still free carry the residual.

    A ``shorted`` phase conducts both ways: its crossing does not stop it."""
    off = event.phase if event is not None and event.kind is EventKind.CURRENT_ZERO else -1
    na, nb, nc = new
    ma, mb, mc = modes
    free_a = ma != 0
    free_b = mb != 0
    free_c = mc != 0
    if shorted is not None:  # a shorted phase's current may change sign: it stays free, out of the sign test
        ma = 0 if shorted[0] else ma
        mb = 0 if shorted[1] else mb
        mc = 0 if shorted[2] else mc
    if ma * na < 0.0 or off == 0:
        na, free_a = 0.0, False
    if mb * nb < 0.0 or off == 1:
        nb, free_b = 0.0, False
    if mc * nc < 0.0 or off == 2:
        nc, free_c = 0.0, False
    residual = na + nb + nc
    n_free = free_a + free_b + free_c
    if residual != 0.0 and n_free:
        d = residual / n_free
        na = na - d if free_a else na
        nb = nb - d if free_b else nb
        nc = nc - d if free_c else nc
    return na, nb, nc


def stator_step(
    i_a: float,
    i_b: float,
    i_c: float,
    theta: float,
    omega_e: float,
    psi: float,
    v_dc: float,
    h: float,
    R: float,
    L: float,
    vd: float,
    topology: Topology | None = None,
) -> StatorStep:
    """Advance the three phase currents through the diode bridge by ``h``.

    ``theta``, ``omega_e``: electrical angle at the step's start and speed;
    ``psi``: peak rotor flux linkage, Wb; ``v_dc``: DC-link voltage, V;
    ``R``, ``L``: phase resistance (ohm) and equivalent inductance (H); ``vd``:
    diode forward drop, V.

    Each topology (which diodes conduct) is integrated with the EMF's exact
    mean over the step and the trapezoidal rule for the resistance; with the
    step means of the currents (``(i_n + i_n+1) / 2``) the discrete energy
    balance ``sum e i = R sum i^2 + (V_dc + 2 V_d) i_dc + d/dt(L i^2 / 2)``
    holds exactly.  Diode events inside the step (:class:`EventKind`) are
    located by linear interpolation refined by one secant step
    (:func:`secant_root`) and the step is split there, so that commutation is
    resolved below the step length: this is what keeps the model accurate at
    the 0.16 ms real-time substep.

    ``topology`` replaces the healthy bridge's diode logic (a faulted bridge,
    :mod:`.faultbridge`); None is the healthy bridge.
    """
    topo = _topology if topology is None else topology
    shorted = None if topology is None else topology.shorted
    v_up = v_dc + vd
    v_lo = -vd
    amp = omega_e * psi
    b = _new_tuple(_Bridge, (v_up, v_lo, amp, R, L))
    th = theta
    rest = h
    s0 = _sines(th)
    acc_sin = acc_dc = acc_sq = 0.0
    forced: tuple[int, int] | None = None
    for seg in range(_MAX_SEGMENTS):
        ea, eb, ec = amp * s0[0], amp * s0[1], amp * s0[2]
        modes = topo(i_a, i_b, i_c, ea, eb, ec, v_up, v_lo)
        if forced is not None and (topology is None or topology.allows(*forced)):
            modes = _with_forced(modes, forced)
        s1 = _sines(th + omega_e * rest)
        sm = _mean_sines(th, omega_e * rest, s0, s1)
        new = _segment(i_a, i_b, i_c, *modes, sm, amp, v_up, v_lo, R, L, rest)
        cur = (i_a, i_b, i_c)
        event = None
        if seg < _MAX_SEGMENTS - 1:
            event = _first_event(b, cur, new, modes, (ea, eb, ec), s1, th, omega_e * rest, shorted)
        part = rest
        forced = None
        if event is not None:
            part, s1, sm, new, forced = _cut_at(b, event, cur, new, modes, s0, th, omega_e, rest)
        na, nb, nc = _stop_crossings(new, modes, event, shorted)
        xa = 0.5 * (i_a + na)
        xb = 0.5 * (i_b + nb)
        xc = 0.5 * (i_c + nc)
        acc_sin += part * (sm[0] * xa + sm[1] * xb + sm[2] * xc)
        if shorted is None:
            acc_dc += part * ((xa if xa > 0.0 else 0.0) + (xb if xb > 0.0 else 0.0) + (xc if xc > 0.0 else 0.0))
        else:  # the + terminal carries the phases on the upper rail, a shorted one with either sign
            acc_dc += part * ((xa if modes[0] > 0 else 0.0) + (xb if modes[1] > 0 else 0.0)
                              + (xc if modes[2] > 0 else 0.0))
        acc_sq += part * (xa * xa + xb * xb + xc * xc)
        i_a, i_b, i_c = na, nb, nc
        if event is None:
            break
        th += omega_e * part
        rest -= part
        s0 = s1
    inv = 1.0 / h
    return StatorStep(i_a, i_b, i_c, acc_sin * inv, acc_dc * inv, acc_sq * inv)
