"""The hil bridge map: cycle-averaged DC current and copper loss, from the mil stator.

At the 1.6 ms frame the electrical cycle cannot be resolved (thesis 5.2.2:
6600 rad/s electrical at full speed), so the hil model takes the cycle
averages from a map (thesis 3.2: "maps to simplify the physical
description") generated from the in-cycle model of :mod:`.machine` itself,
at construction, with the model's own parameters.

Dimensional analysis makes the map small.  The diode drops only add to the
DC voltage (``V' = V_dc + 2 V_d``); measuring time in electrical radians and
current in ``V' / (omega_e L)``, the periodic steady state of the bridge
depends on two numbers only:

* ``a = omega_e psi / V'``, the EMF amplitude over the DC voltage (the
  bridge conducts for ``a > 1 / sqrt(3)``), and
* ``b = R_s / (omega_e L)``, the phase resistance over the reactance.

The map holds, on a grid of ``(a, b)``, ``G = <i_dc> / (psi / L)`` and
``H = <sum i_k^2> / (psi / L)^2``.  The hil model turns them into
``I_dc = psi/L G`` and ``P_cu = R_s (psi/L)^2 H`` and takes the torque from
power, ``T = (V' I_dc + P_cu) / omega_m`` plus friction, so that its energy
balance holds by construction.

Each grid point is the periodic steady state of :func:`.stator.stator_step`
found by Newton's method on the sixth-period map (the bridge repeats every
60 electrical degrees with the phases relabelled and the signs flipped).

**Temperature.**  A winding's resistance follows its temperature
(:mod:`.thermal`).  ``R_s`` enters the map only through ``b`` and the
``R_s (psi/L)^2`` scale of the copper loss, so a hot stator is a move along
the map's own ``b`` axis: the grid spans ``b`` for ``R_s`` from
``MAP_TEMP_RANGE_C``'s coldest to its hottest winding, and the per-step
lookup takes the present ``R_s`` (nothing is regenerated, nothing is
corrected).

**Regeneration.**  The grid's extent follows the parameters (the largest
rotor speed, the largest flux linkage ``psi(V_max / R_r)`` of the coldest
field winding, the smallest DC voltage, ``R_s`` over the temperature range
and ``L``), rounded outwards to powers of two so that small
parameter changes reuse a map; the map is cached in memory by the tuple of
grid bounds, sizes and integration resolution (its "parameter hash").  A
parameter set that needs a wider grid, or a different resolution, gets a new
map at construction; nothing is stored on disk.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Final

from mypy_extensions import mypyc_attr

from auxhil.devices.alternator.machine import MachineParams, SteadyCycle
from auxhil.devices.alternator.stator import TWO_PI, stator_step
from auxhil.lazynumpy import np

LOG = logging.getLogger(__name__)

#: conduction threshold of ``a``: the line EMF peak sqrt(3) a must exceed 1
A_CUT_IN: Final = 1.0 / math.sqrt(3.0)

#: highest field-supply voltage the map's flux range assumes, V
_FIELD_VOLTAGE_MAX_V = 18.0

#: winding temperatures the map's ``b`` axis spans, C (beyond them ``b`` is held at the grid's edge)
MAP_TEMP_RANGE_C = (-40.0, 250.0)


@mypyc_attr(native_class=False)
@dataclass(frozen=True)
class BridgeMap:
    """``G(a, b)`` and ``H(a, b)`` on ``s = sqrt(ln(a / a_c))`` by ``y = ln(b)``, bilinear.

    The square root crowds the points towards cut-in, where the current rises
    like ``(a - a_c)^(3/2)``.
    """

    #: grid step in s, -
    x_step: float
    #: points in x (the first at cut-in)
    n_a: int
    #: ln of the smallest b, -
    y0: float
    #: grid step in y, -
    y_step: float
    #: points in y
    n_b: int
    #: G[i][j] at x_i, y_j: mean DC current over psi/L
    g: tuple[tuple[float, ...], ...]
    #: H[i][j] at x_i, y_j: mean sum of squared phase currents over (psi/L)^2
    h: tuple[tuple[float, ...], ...]
    #: the cache key the map was generated for
    key: tuple[float | int, ...]

    @property
    def a_max(self) -> float:
        return A_CUT_IN * math.exp((self.x_step * (self.n_a - 1)) ** 2)

    @functools.cached_property
    def cells(self) -> tuple[tuple[tuple[float, ...], ...], ...]:
        """Per grid cell ``[i][j]``: its corners at ``j`` and their steps to ``j + 1``.

        ``(G[i][j], G[i][j+1] - G[i][j], G[i+1][j], G[i+1][j+1] - G[i+1][j])``
        and the same four of ``H``: the differences the bilinear lookup takes,
        taken once (for :class:`CycleAverager`; computed on first use).
        """
        g, hh = self.g, self.h
        return tuple(
            tuple(
                (g[i][j], g[i][j + 1] - g[i][j], g[i + 1][j], g[i + 1][j + 1] - g[i + 1][j],
                 hh[i][j], hh[i][j + 1] - hh[i][j], hh[i + 1][j], hh[i + 1][j + 1] - hh[i + 1][j])
                for j in range(self.n_b - 1)
            )
            for i in range(self.n_a - 1)
        )

    def a_cell(self, a: float) -> tuple[int, float, bool, float]:
        """The grid cell ``i`` along ``a`` (above cut-in), the fraction in it, whether ``a`` is beyond
        the grid (held at its edge) and ``sqrt(ln(a / a_cut_in))``, the grid's coordinate times ``x_step``."""
        sq = math.sqrt(math.log(a / A_CUT_IN))
        x = sq / self.x_step
        top = self.n_a - 1
        if x >= top:
            return top - 1, 1.0, True, sq
        i = int(x)
        return i, x - i, False, sq

    def b_cell(self, b: float) -> tuple[int, float]:
        """The grid cell ``j`` along ``b`` and the fraction ``fy`` in it (held at the grid's edges)."""
        y = (math.log(b) - self.y0) / self.y_step if b > 0.0 else 0.0
        jtop = self.n_b - 1
        if y <= 0.0:
            return 0, 0.0
        if y >= jtop:
            return jtop - 1, 1.0
        j = int(y)
        return j, y - j

    def lookup(self, a: float, b: float) -> tuple[float, float, float]:
        """``(G, H, dG/dln(a))`` at ``(a, b)``; zero below cut-in, held at the grid's edges."""
        if a <= A_CUT_IN:
            return 0.0, 0.0, 0.0
        i, fx, outside, sq = self.a_cell(a)
        j, fy = self.b_cell(b)
        g0 = self.g[i]
        g1 = self.g[i + 1]
        h0 = self.h[i]
        h1 = self.h[i + 1]
        ga = g0[j] + fy * (g0[j + 1] - g0[j])
        gb = g1[j] + fy * (g1[j + 1] - g1[j])
        ha = h0[j] + fy * (h0[j + 1] - h0[j])
        hb = h1[j] + fy * (h1[j + 1] - h1[j])
        # dG/dln(a) = dG/ds / (2 s)
        slope = 0.0 if outside or sq <= 0.0 else (gb - ga) / self.x_step / (2.0 * sq)
        return ga + fx * (gb - ga), ha + fx * (hb - ha), slope


def _sixth(
    xa: float, xb: float, a: float, b: float, n: int
) -> tuple[float, float, float, float]:
    """Integrate 60 electrical degrees from ``theta = 0`` in normalised units.

    Returns the relabelled end state (the fixed point of this map is the
    periodic steady state) and the sixth-period means of ``i_dc`` and
    ``sum i^2``.
    """
    dth = (math.pi / 3.0) / n
    ia, ib, ic = xa, xb, -xa - xb
    acc_dc = acc_sq = 0.0
    for k in range(n):
        r = stator_step(ia, ib, ic, k * dth, 1.0, a, 1.0, dth, b, 1.0, 0.0)
        ia, ib, ic = r.i_a, r.i_b, r.i_c
        acc_dc += r.i_dc
        acc_sq += r.current_sq
    # i(pi/3) relabelled to theta = 0: x_a = -i_c, x_b = -i_a
    return -ic, -ia, acc_dc / n, acc_sq / n


def periodic_point(
    a: float, b: float, steps_per_period: int, guess: tuple[float, float] = (0.0, 0.0)
) -> tuple[float, float, tuple[float, float]]:
    """Mean ``i_dc`` and ``sum i^2`` (normalised) of the bridge's periodic steady state.

    Newton's method with a finite-difference Jacobian on the sixth-period
    map; if it does not settle, plain iteration (the physical transient)
    finishes the job.  Returns ``(F, S, state at theta = 0)``.
    """
    n = max(2, steps_per_period // 6)
    xa, xb = guess
    tol = 1e-9 * max(1.0, a)
    for _ in range(12):
        ya, yb, _dc, _sq = _sixth(xa, xb, a, b, n)
        ra, rb = ya - xa, yb - xb
        if abs(ra) + abs(rb) < tol:
            break
        eps = 1e-6 * max(1.0, abs(xa) + abs(xb))
        pa, pb, *_ = _sixth(xa + eps, xb, a, b, n)
        qa, qb, *_ = _sixth(xa, xb + eps, a, b, n)
        # Jacobian of the residual r(x) = S(x) - x
        j11 = (pa - ya) / eps - 1.0
        j21 = (pb - yb) / eps
        j12 = (qa - ya) / eps
        j22 = (qb - yb) / eps - 1.0
        det = j11 * j22 - j12 * j21
        if det == 0.0 or not math.isfinite(det):
            xa, xb = ya, yb
            continue
        xa -= (j22 * ra - j12 * rb) / det
        xb -= (-j21 * ra + j11 * rb) / det
    else:
        # fall back on the transient: it decays like exp(-b theta)
        sixths = min(6000, math.ceil(12.0 / (b * math.pi / 3.0)))
        for _ in range(sixths):
            xa, xb, *_ = _sixth(xa, xb, a, b, n)
    _ya, _yb, dc, sq = _sixth(xa, xb, a, b, n)
    return dc, sq, (xa, xb)


def map_key(p: MachineParams, omega_m_max: float) -> tuple[float | int, ...]:
    """The grid a parameter set needs, rounded outwards: the map's cache key."""
    L = p.phase_inductance_h
    cold, hot = MAP_TEMP_RANGE_C
    r_lo = p.stator_resistance_at(cold)
    r_hi = p.stator_resistance_at(hot)
    omega_e_max = p.pole_pairs * omega_m_max
    psi_max = p.flux_linkage_wb(_FIELD_VOLTAGE_MAX_V / p.rotor_resistance_at(cold))
    v_min = p.hil_map_min_dc_voltage_v
    a_max = max(2.0 * A_CUT_IN, omega_e_max * psi_max / v_min)
    b_lo = r_lo / (omega_e_max * L)
    b_hi = max(2.0 * b_lo, r_hi * psi_max / (A_CUT_IN * v_min * L))
    x_max = math.ceil(2.0 * math.log(a_max / A_CUT_IN)) / 2.0
    y_lo = math.floor(math.log2(b_lo))
    y_hi = math.ceil(math.log2(b_hi))
    return (x_max, float(y_lo), float(y_hi), p.hil_map_points_a, p.hil_map_points_b, p.hil_map_steps_per_period)


_CACHE: dict[tuple[float | int, ...], BridgeMap] = {}
_LOCK = threading.Lock()


def bridge_map(p: MachineParams, omega_m_max: float) -> BridgeMap:
    """The map for these parameters: from the cache, or generated now."""
    key = map_key(p, omega_m_max)
    with _LOCK:
        cached = _CACHE.get(key)
        if cached is None:
            cached = generate(key)
            _CACHE[key] = cached
    return cached


def generate(key: tuple[float | int, ...]) -> BridgeMap:
    """Generate the map for a cache key (see :func:`map_key`)."""
    x_max, y_lo, y_hi, n_a, n_b, steps = key
    n_a = int(n_a)
    n_b = int(n_b)
    steps = int(steps)
    start = time.perf_counter()
    x_step = math.sqrt(float(x_max)) / (n_a - 1)
    y0 = float(y_lo) * math.log(2.0)
    y_step = (float(y_hi) - float(y_lo)) * math.log(2.0) / (n_b - 1)
    g = [[0.0] * n_b for _ in range(n_a)]
    hh = [[0.0] * n_b for _ in range(n_a)]
    for j in range(n_b):
        b = math.exp(y0 + j * y_step)
        guess = (0.0, 0.0)
        prev_a = A_CUT_IN
        for i in range(1, n_a):
            a = A_CUT_IN * math.exp((i * x_step) ** 2)
            scaled = (guess[0] * a / prev_a, guess[1] * a / prev_a)
            dc, sq, guess = periodic_point(a, b, steps, scaled)
            prev_a = a
            # normalised current unit V'/(omega L) = (psi/L) / a
            g[i][j] = dc / a
            hh[i][j] = sq / (a * a)
    LOG.debug("alternator bridge map %s generated in %.2f s", key, time.perf_counter() - start)
    return BridgeMap(
        x_step=x_step,
        n_a=n_a,
        y0=y0,
        y_step=y_step,
        n_b=n_b,
        g=tuple(tuple(r) for r in g),
        h=tuple(tuple(r) for r in hh),
        key=key,
    )


@mypyc_attr(allow_interpreted_subclasses=True)
class CycleAverager:
    """:func:`cycle_average` for one machine and map, the per-step path of the hil model.

    The machine's constants and the map's grid are read once here, and the
    bilinear lookup of :meth:`BridgeMap.lookup` is written out in the call (no
    intermediate calls or tuples), with the differences along ``b`` taken from
    :attr:`BridgeMap.cells` and ``ln(omega_e L)`` memoised on the speed.  The
    arithmetic is that of :meth:`BridgeMap.lookup` scaled as the module
    docstring says, but for ``ln b`` taken as ``ln R - ln(omega_e L)`` (a
    rounding apart: ``tests/devices/alternator/test_alt_hotpath.py`` holds it to
    rtol 1e-12).
    """

    def __init__(self, bmap: BridgeMap, p: MachineParams) -> None:
        self.bmap = bmap
        self._pole_pairs = p.pole_pairs
        self._vd2 = 2.0 * p.diode_forward_drop_v
        self._L = p.phase_inductance_h
        self._x_step = bmap.x_step
        self._cells = bmap.cells
        self._y0 = bmap.y0
        self._y_step = bmap.y_step
        self._j_top = bmap.n_b - 1
        #: memo (omega_e, ln(omega_e L)): the speed's share of ``ln b = ln R - ln(omega_e L)``; the real-time
        #: frame often holds the speed between CAN frames, while R moves with the winding's temperature
        self._ln_wl: tuple[float, float] = (math.nan, 0.0)

    def average(self, omega_m: float, psi: float, v_dc: float, R: float) -> tuple[float, float, float]:
        """Cycle-mean ``(I_dc, P_cu, dI_dc/dV_dc)`` at rotor speed, flux linkage, DC voltage and phase resistance.

        (A method rather than ``__call__``: CPython calls a plain method faster.)
        """
        omega_e = self._pole_pairs * omega_m
        v_b = v_dc + self._vd2
        if omega_e <= 0.0 or psi <= 0.0 or v_b <= 0.0:
            return 0.0, 0.0, 0.0
        L = self._L
        a = omega_e * psi / v_b
        if a <= A_CUT_IN:
            return 0.0, 0.0, 0.0
        # -- BridgeMap.lookup(a, b), inline; the b axis first: BridgeMap.b_cell(R / (omega_e L)) with
        # ln b = ln R - ln(omega_e L) (the speed's part memoised)
        ln_wl = self._ln_wl
        if ln_wl[0] != omega_e:
            ln_wl = (omega_e, math.log(omega_e * L))
            self._ln_wl = ln_wl
        y = (math.log(R) - ln_wl[1] - self._y0) / self._y_step
        j_top = self._j_top
        if y <= 0.0:
            j, fy = 0, 0.0
        elif y >= j_top:
            j, fy = j_top - 1, 1.0
        else:
            j = int(y)
            fy = y - j
        i, fx, outside, sq = self.bmap.a_cell(a)
        x_step = self._x_step
        g00, dg0, g10, dg1, h00, dh0, h10, dh1 = self._cells[i][j]
        ga = g00 + fy * dg0
        gb = g10 + fy * dg1
        ha = h00 + fy * dh0
        hb = h10 + fy * dh1
        # dG/dln(a) = dG/ds / (2 s)
        slope = 0.0 if outside or sq <= 0.0 else (gb - ga) / x_step / (2.0 * sq)
        g = ga + fx * (gb - ga)
        h = ha + fx * (hb - ha)
        # -- end of the lookup
        scale = psi / L
        # dI/dV' = scale dG/dln(a) dln(a)/dV' = -scale slope / V'
        return scale * g, R * scale * scale * h, -scale * slope / v_b


def cycle_average(
    bmap: BridgeMap, p: MachineParams, omega_m: float, psi: float, v_dc: float, R: float | None = None
) -> tuple[float, float, float]:
    """Cycle-mean ``(I_dc, P_cu, dI_dc/dV_dc)`` at rotor speed, flux linkage and DC voltage.

    ``I_dc = psi/L G(a, b)``, ``P_cu = R_s (psi/L)^2 H(a, b)`` with
    ``a = omega_e psi / (V_dc + 2 V_d)``, ``b = R_s / (omega_e L)``; zero below
    cut-in.  ``R``: the phase resistance at the winding's temperature (default:
    as given).  (A one-off evaluation; a model keeps a :class:`CycleAverager`.)
    """
    return CycleAverager(bmap, p).average(omega_m, psi, v_dc, p.stator_resistance_ohm if R is None else R)


def hil_steady_cycle(
    bmap: BridgeMap, p: MachineParams, omega_m: float, i_f: float, v_dc: float, stator_temp_c: float | None = None
) -> SteadyCycle:
    """The hil model's cycle averages at a fixed operating point (compare :func:`.machine.mil_steady_cycle`).

    The torque is taken from power: ``T_em omega_m = (V_dc + 2 V_d) I_dc + P_cu``; the iron and
    stray load losses are added to it.  ``stator_temp_c``: the winding's temperature (default: the initial one).
    """
    R = p.stator_resistance_at(p.initial_temp_c if stator_temp_c is None else stator_temp_c)
    psi = p.flux_linkage_wb(i_f)
    i_dc, p_cu, _ = cycle_average(bmap, p, omega_m, psi, v_dc, R)
    p_diode = 2.0 * p.diode_forward_drop_v * i_dc
    p_dc = v_dc * i_dc
    t_em = (p_dc + p_diode + p_cu) / omega_m if omega_m > 0.0 else 0.0
    return SteadyCycle(
        torque_em_nm=t_em,
        torque_friction_nm=p.friction_torque(omega_m),
        i_dc_a=i_dc,
        copper_loss_w=p_cu,
        diode_loss_w=p_diode,
        dc_power_w=p_dc,
        omega_m=omega_m,
        torque_trace=np.full(1, t_em),
        trace_step_s=0.0,
        iron_loss_w=p.iron_loss_w(omega_m, psi),
        stray_loss_w=p.stray_loss_w(omega_m, p_cu / R),
    )


__all__ = [
    "A_CUT_IN",
    "MAP_TEMP_RANGE_C",
    "TWO_PI",
    "BridgeMap",
    "CycleAverager",
    "bridge_map",
    "cycle_average",
    "generate",
    "hil_steady_cycle",
    "map_key",
    "periodic_point",
]
