"""The hil compressor (:class:`~auxhil.devices.compressor.model.Compressor`) for ``N`` compressors at once.

Every parameter and state is an array over the ``N`` compressors (a sweep's
points), the trapped masses of shape ``(C, N)`` (``C`` the largest cylinder
count; a compressor with fewer cylinders has the rest masked out, as a
shorter Gauss rule has zero weights).  One :meth:`VectorCompressorHil.step`
advances them all with numpy.  What the scalar model decides per frame by
branches is decided here per element by masks, each branch evaluated and the
right one kept:

* the clutch (locked, slipping, re-locking) and the stroke control
  (external characteristic or internal PI controller, the torque limit);
* each cylinder's sweep: which dead centre lies ahead, whether the sweep
  passes it (the stretch beyond it computed for those cylinders only), where
  on each stretch the valve ahead opens (:func:`.kernel.stretch`);
* the kernel the scalar model picks: the mean sweep in the hil frame, the
  instantaneous torque for a shaft at rest, a long sweep cut into equal
  passes; the blow-by explicit while turning, the exact logistic at rest.

The arithmetic is that of the readable kernel (:mod:`.kernel`) and of
:mod:`.leakage`, with what :mod:`.fast` does differently without changing the
physics: volumes by the angle-sum identities (the only trigonometry is per
compressor), the inertia torque's second harmonic and ``sum p_cc dV`` in
closed form.  The constants are taken from scalar :class:`Compressor`
objects built from each compressor's parameters.  Results agree with ``N``
scalar plants to ``rtol = 1e-12`` (with an absolute floor of 1e-12 of each
signal's range) rather than bit for bit: numpy's ``exp``, ``log``, ``cos``
and powers may differ from ``math``'s in the last bit, and the sums run in
another order (``tests/devices/test_compressor_vector.py``).

Speed: belt + compressor + pump, about 700 plants per core in real time at
``N = 1000`` on a loaded 2-core machine, 17x the plants stepped one by one;
the compressor is two thirds of the whole vector plant's step
(``benchmarks/vector_bench.py``, ``docs/speed.md``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import ClassVar, NamedTuple

import numpy as np

from auxhil.devices.compressor.kernel import MAX_SWEEP_RAD, PI, TWO_PI
from auxhil.devices.compressor.leakage import MAX_SUCTION_DROP
from auxhil.devices.compressor.model import Compressor, CompressorState
from auxhil.devices.compressor.params import CompressorParams
from auxhil.errors import ModelError
from auxhil.plant.base import SHAFT_ACCEL
from auxhil.signals import RAD_S_TO_RPM

Array = np.ndarray
#: a cylinder within this relative volume of its suction limit has the valve open (:mod:`.leakage`)
_OPEN = 1.0 + 1e-12


class VectorCompressorState(NamedTuple):
    """:class:`CompressorState` of ``N`` compressors, one array each."""

    #: shaft angle in [0, 2 pi), rad, (N,)
    theta_rad: Array
    #: trapped mass per cylinder, kg, (C, N); cylinders a compressor does not have hold 1.0
    mass_kg: Array
    #: swash plate angle, rad, (N,)
    alpha_rad: Array
    #: speed of the shaft behind the clutch, rad/s, (N,)
    shaft_speed_rad_s: Array
    #: clutch capacity share 0..1, (N,)
    clutch: Array
    #: the clutch is locked, (N,) bool
    locked: Array
    #: integral part of the internal controller, (N,)
    integrator: Array


class _Stretch(NamedTuple):
    mass_kg: Array
    work_j: Array
    discharged_kg: Array


class _Gas(NamedTuple):
    """The per-compressor constants a stretch needs, as rows of ``N`` (or gathered for some cylinders)."""

    C: Array
    ng: Array
    omg: Array
    p_l: Array
    p_r: Array
    v_l: Array
    v_r: Array

    def take(self, plants: Array) -> _Gas:
        return _Gas(*(a[plants] for a in self))


def _arr(values: Sequence[float]) -> Array:
    return np.array(values, dtype=float)


def _padded(rows: Sequence[Sequence[float]], fill_last: bool = True, fill: float = 0.0) -> Array:
    """Rows of different lengths as one array, each padded with its last value (or ``fill``)."""
    width = max(len(r) for r in rows)
    return np.array([list(r) + [r[-1] if fill_last else fill] * (width - len(r)) for r in rows], dtype=float)


def _pick(mask: Array, a: Array, b: Array) -> Array:
    """``np.where(mask, a, b)`` for finite ``a`` and ``b`` by arithmetic: exact (``x * 1 + 0 = x``) and, with
    the unpredictable masks of the cylinders, several times faster than ``np.where``."""
    return a * mask + b * ~mask


def _interp_held(xs: Array, ys: Array, x: Array) -> Array:
    """Per row, the piecewise linear curve through ``(xs, ys)`` at ``x``, held at its ends (bisect_right)."""
    rows = np.arange(xs.shape[0])
    i = np.sum(xs <= x[:, None], axis=1)
    j = np.clip(i, 1, xs.shape[1] - 1)
    x0, x1 = xs[rows, j - 1], xs[rows, j]
    y0, y1 = ys[rows, j - 1], ys[rows, j]
    with np.errstate(invalid="ignore", divide="ignore"):
        inner = y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    out = np.where(x >= xs[:, -1], ys[:, -1], inner)
    return np.where(x <= xs[:, 0], ys[:, 0], out)


def _polytrope_work(g: _Gas, m: Array, va: Array, ve: Array, polytropic: bool) -> Array:
    """:func:`.kernel.polytrope_work` per cylinder (``ve == va`` gives ``log 1 = 0``, so 0 J)."""
    x = np.log(ve / va)
    pv = g.C * (va / m) ** g.ng * va
    if polytropic:
        return pv * (np.expm1(g.omg * x) / g.omg)
    return pv * np.where(np.abs(g.omg) > 1e-9, np.expm1(g.omg * x) / g.omg, x)


def _stretch(g: _Gas, m: Array, va: Array, vb: Array, comp: Array, valve: tuple[Array, Array],
             polytropic: bool) -> _Stretch:
    """:func:`.kernel.stretch` per cylinder: a shut polytrope until the valve ahead opens, then its pressure.

    ``comp``: the cylinder compresses (the discharge valve ahead) or expands (the suction valve);
    ``valve``: the specific volume and pressure of the valve ahead.
    """
    v_valve, p_valve = valve
    sgn = comp * 2.0 - 1.0
    v_open = m * v_valve
    shut = (vb - v_open) * sgn >= 0.0  # compressing: vb >= v_open; expanding: vb <= v_open
    # the polytrope ends where the valve opens, or at the start if it is open already (min / max by sgn)
    ve = _pick(shut, vb, sgn * np.minimum(sgn * v_open, sgn * va))
    m_end = _pick(shut, m, vb / v_valve)
    work = _polytrope_work(g, m, va, ve, polytropic) + p_valve * (vb - ve)
    return _Stretch(m_end, work, (m - m_end) * (comp & ~shut))


class VectorCompressorHil:
    """``N`` hil compressors: ``x_next, y = step(h, x, u, shaft_speed)`` with arrays of shape ``(N,)``."""

    name: ClassVar[str] = "compressor"
    belt_key: ClassVar[str] = "compressor"
    inputs: ClassVar[tuple[str, ...]] = Compressor.inputs
    outputs: ClassVar[Mapping[str, str]] = Compressor.outputs
    torque_output: ClassVar[str] = Compressor.torque_output

    def __init__(self, params: Sequence[CompressorParams]) -> None:
        if len(params) == 0:
            raise ModelError("expected at least one compressor, but got none")
        built: dict[str, Compressor] = {}  # equal parameter sets share one scalar model (its tables take ~10 ms)
        for p in params:
            if repr(p) not in built:
                built[repr(p)] = Compressor(p, "hil")
        models = [built[repr(p)] for p in params]
        self.models = models
        self.n = len(models)
        self.inertia_kg_m2 = _arr([m.inertia_kg_m2 for m in models])
        self._cylinders = np.array([m.n for m in models])
        width = int(self._cylinders.max())
        #: (C, N): the cylinder exists
        self._active = np.arange(width)[:, None] < self._cylinders[None, :]
        self._masked = not bool(self._active.all())
        self._phases = _padded([m.phases for m in models], fill_last=False).T.copy()
        self._cos_phi = _padded([m.losses.cos_phi for m in models], fill_last=False, fill=1.0).T.copy()
        self._sin_phi = _padded([m.losses.sin_phi for m in models], fill_last=False).T.copy()
        self._gamma = _arr([m.gamma for m in models])
        self._C = _arr([m.C for m in models])
        self._polytropic = bool((np.abs(1.0 - self._gamma) > 1e-9).all())
        self._area = _arr([m.area_m2 for m in models])
        self._r = _arr([m.r for m in models])
        self._tan_max = _arr([m.tan_max for m in models])
        self._ar = _arr([m._ar for m in models])
        self._vc = _arr([m._vc for m in models])
        self._fixed_tdc = np.array([m._fixed_tdc for m in models])
        self._v_off_centre = _arr([m._v_off_centre for m in models])
        self._p_l = _arr([m.p_l for m in models])
        self._p_r = _arr([m.p_r for m in models])
        self._p_cc = _arr([m.p_cc for m in models])
        self._mp = _arr([m.params.piston_mass_kg for m in models])
        self._mu_r = _arr([m.params.friction_coefficient * m.r for m in models])
        #: the inertia torque's second harmonic sum exp(-2 j phi_i): n for one or two pistons, else 0
        self._s2 = np.where(self._cylinders <= 2, self._cylinders, 0).astype(float)
        # Gauss points of the friction mean, (Q, 1, N): padded with weight 0
        self._xi = _padded([[q[0] for q in m.cylinders.quad] for m in models]).T[:, None, :].copy()
        self._wq = _padded([[q[1] for q in m.cylinders.quad] for m in models], fill_last=False).T[:, None, :].copy()
        self._suction_k = _arr([m._suction_k for m in models])
        self._discharge_k = _arr([m._discharge_k for m in models])
        self._drop_cap = _arr([MAX_SUCTION_DROP * m.p_l for m in models])
        self._conductance = _arr([m.losses.conductance for m in models])
        self._all_leak = bool((self._conductance > 0.0).all())
        self._enthalpy = _arr([m.enthalpy_rise_j_kg for m in models])
        self._max_flow = _arr([m.max_mass_flow_kg_s for m in models])
        self._internal = np.array([m.params.control == "internal" for m in models])
        #: (ac_duty, stroke of that duty): the duty changes only with a command frame
        self._duty_cache: tuple[Array, Array] = (np.full(self.n, np.nan), np.zeros(self.n))
        self._kp = _arr([m.params.controller_kp for m in models])
        self._ki = _arr([m.params.controller_ki_per_s for m in models])
        self._swash_tau = _arr([m.params.swash_time_constant_s for m in models])
        self._clutch_s = _arr([m.params.clutch_engage_s for m in models])
        self._clutch_cap = _arr([m.params.clutch_torque_capacity_nm for m in models])
        self._j_s = _arr([m.params.shaft_inertia_kg_m2 for m in models])
        self._duty = _padded([m._duty for m in models])
        self._stroke = _padded([m._stroke for m in models])
        # the mean-torque tables of the torque limit: (N, 9, S) over (N, S) strokes, padded with the last stroke
        width_s = max(len(m._stroke_grid) for m in models)
        self._table = np.array([[list(r) + [r[-1]] * (width_s - len(r)) for r in m._table_rows] for m in models])
        self._stroke_grid = _padded([m._stroke_grid for m in models])
        self._table_top = _arr([m._table_speeds[-1] for m in models])
        self._table_max = _arr([m._table_max_nm for m in models])
        self._decay_h = np.nan
        self._decay = np.zeros(self.n)

    # -- states ------------------------------------------------------------

    def initial_state(self) -> VectorCompressorState:
        return self.stack([m.initial_state() for m in self.models])

    def stack(self, states: Sequence[CompressorState]) -> VectorCompressorState:
        """Scalar states (one per compressor) as one vector state."""
        mass = np.ones(self._active.shape)
        for i, s in enumerate(states):
            mass[: len(s.mass_kg), i] = s.mass_kg
        return VectorCompressorState(
            _arr([s.theta_rad for s in states]), mass, _arr([s.alpha_rad for s in states]),
            _arr([s.shaft_speed_rad_s for s in states]), _arr([s.clutch for s in states]),
            np.array([s.locked for s in states]), _arr([s.integrator for s in states]),
        )

    def finite(self, x: VectorCompressorState) -> Array:
        """Per compressor: every number of its state is finite, (N,) bool."""
        ok = np.isfinite(x.theta_rad) & np.isfinite(x.alpha_rad) & np.isfinite(x.shaft_speed_rad_s)
        ok &= np.isfinite(x.clutch) & np.isfinite(x.integrator)
        return ok & np.isfinite(x.mass_kg).all(axis=0)

    def reset_where(self, bad: Array, x: VectorCompressorState) -> VectorCompressorState:
        """``x`` with the compressors flagged ``bad`` back at their initial state."""
        x0 = self.initial_state()
        return VectorCompressorState(*(np.where(bad, a0, a) for a, a0 in zip(x, x0)))

    def idle_outputs(self) -> dict[str, Array]:
        return {name: np.zeros(self.n) for name in self.outputs}

    # -- the cylinders -----------------------------------------------------

    def _sum(self, a: Array) -> Array:
        """Sum over the cylinders a compressor has, (N,) (a masked cylinder holds finite values)."""
        return (a * self._active).sum(axis=0) if self._masked else a.sum(axis=0)

    def _sweep(self, theta: Array, dtheta: Array, mass: Array, tan_a: Array, alpha: Array, w: Array, wdot: Array,
               g: _Gas) -> tuple[Array, Array, Array, Array]:
        """:func:`.kernel.sweep` with ``average`` for every compressor: masses after, torque, discharged, indicated.

        The mean over the sweep where ``1e-12 < dtheta <= MAX_SWEEP_RAD`` (longer sweeps in equal passes),
        the instantaneous torque at the start elsewhere (a shaft at rest).
        """
        passes = np.where(dtheta > MAX_SWEEP_RAD, np.ceil(dtheta / MAX_SWEEP_RAD), 1.0)
        if not (passes > 1.0).any():
            return self._sweep_pass(theta, dtheta, mass, tan_a, alpha, w, wdot, g)
        d = dtheta / passes
        torque = discharged = indicated = np.zeros(self.n)
        for i in range(int(passes.max())):
            on = i < passes
            m_i, t_i, d_i, e_i = self._sweep_pass(theta + i * d, d, mass, tan_a, alpha, w, wdot, g)
            mass = np.where(on, m_i, mass)
            torque = torque + np.where(on, t_i, 0.0)
            discharged = discharged + np.where(on, d_i, 0.0)
            indicated = indicated + np.where(on, e_i, 0.0)
        return mass, torque / passes, discharged, indicated

    def _cylinder_ends(
        self, g: _Gas, m: Array, va: Array, vb: Array, vx: Array, comp: Array, cross: Array
    ) -> tuple[_Stretch, Array]:
        """Each cylinder's sweep (:func:`.kernel.sweep_cylinder`): the stretch to ``vx`` (the dead centre, or
        ``vb`` when the sweep passes none), then for the cylinders that ``cross`` the stretch beyond it.
        Returns the whole sweep's outcome and the mass at the dead centre."""
        poly = self._polytropic
        ahead = (_pick(comp, g.v_r, g.v_l), _pick(comp, g.p_r, g.p_l))
        first = _stretch(g, m, va, vx, comp, ahead, poly)
        where = np.flatnonzero(cross)
        if where.size == 0:
            return first, first.mass_kg
        plants = where % self.n
        m1 = first.mass_kg.ravel()[where]
        g2 = g.take(plants)
        comp2 = ~comp.ravel()[where]
        second = _stretch(g2, m1, vx.ravel()[where], vb.ravel()[where], comp2,
                          (_pick(comp2, g2.v_r, g2.v_l), _pick(comp2, g2.p_r, g2.p_l)), poly)
        mass = first.mass_kg.copy()
        work = first.work_j.copy()
        disc = first.discharged_kg.copy()
        mass.ravel()[where] = second.mass_kg
        work.ravel()[where] += second.work_j
        disc.ravel()[where] += second.discharged_kg
        return _Stretch(mass, work, disc), first.mass_kg

    def _sweep_pass(self, theta: Array, dtheta: Array, mass: Array, tan_a: Array, alpha: Array, w: Array,
                    wdot: Array, g: _Gas) -> tuple[Array, Array, Array, Array]:
        """One pass of :func:`.kernel.sweep_mean` (or :func:`.kernel.sweep_instant` where ``dtheta <= 1e-12``).

        Cylinder volumes from ``cos``/``sin`` of the shaft angle and of the pistons' phases by the angle-sum
        identities (as :mod:`.fast`), so that the only trigonometry is per compressor.
        """
        rt = self._r * tan_a
        k = self._ar * tan_a
        v_off = np.where(self._fixed_tdc, self._vc + k, self._v_off_centre)
        ct, st = np.cos(theta), np.sin(theta)
        cd, sd = np.cos(dtheta), np.sin(dtheta)
        cos_psi = ct * self._cos_phi + st * self._sin_phi  # cos(theta - phi), (C, N)
        sin_psi = st * self._cos_phi - ct * self._sin_phi
        va = v_off + k * cos_psi
        vb = v_off + k * (cos_psi * cd - sin_psi * sd)  # at psi + dtheta
        m = np.minimum(np.maximum(mass, va / g.v_l), va / g.v_r)
        psi = theta - self._phases
        pm = psi + TWO_PI * (psi < 0.0) if (theta < TWO_PI).all() else psi % TWO_PI  # psi % 2 pi
        comp = pm < PI
        dist = PI * (2.0 - comp) - pm  # to the dead centre ahead: pi - pm compressing, 2 pi - pm expanding
        cross = dtheta > dist
        vx = _pick(cross, v_off - (comp * 2.0 - 1.0) * k, vb)  # the dead centre: v_off -+ k
        end, m_second = self._cylinder_ends(g, m, va, vb, vx, comp, cross)
        work = self._sum(end.work_j)
        discharged = self._sum(end.discharged_kg)
        # sum p_cc dV: zero for two or more equally spaced pistons
        back = np.where(self._cylinders == 1, self._p_cc * k * (np.cos(theta + dtheta) - ct), 0.0)
        fr = np.where(w > 0.0, self._mu_r / np.cos(alpha), 0.0)
        fric = self._friction(g, m, m_second, cos_psi, sin_psi, dist, dtheta, v_off, k, rt, w, wdot) \
            if (fr > 0.0).any() else np.zeros(self.n)
        inertia = self._mean_inertia(theta, dtheta, rt, w, wdot, cd, sd)
        with np.errstate(divide="ignore", invalid="ignore"):
            mean = (back - work) / dtheta + inertia + fr * fric
        moving = dtheta > 1e-12
        if moving.all():
            return end.mass_kg, mean, discharged, back - work
        # the instantaneous torque at theta (a shaft at rest: no gas moves when dtheta == 0)
        q0 = self._axial_force(self._pressure(g, m, va), rt, cos_psi, sin_psi, w, wdot)
        instant = self._sum(q0 * rt * sin_psi) + fr * self._sum(np.abs(q0))
        still = dtheta == 0.0
        return (np.where(still, m, end.mass_kg), np.where(moving, mean, instant),
                np.where(still, 0.0, discharged), np.where(still, 0.0, back - work))

    def _friction(self, g: _Gas, m: Array, m_second: Array, cos_psi: Array, sin_psi: Array, dist: Array,
                  dtheta: Array, v_off: Array, k: Array, rt: Array, w: Array, wdot: Array) -> Array:
        """Weighted ``sum |Q|`` at the Gauss points of the sweep, each with the pressure of its stretch, (N,).

        One Gauss point at a time on ``(C, N)`` arrays, summed in the points' order (as ``sum(axis=0)`` over
        them): numpy's ``(Q, C, N)`` broadcasts of the ``(Q, 1, N)`` angles cost 2.5x the same arithmetic
        on ``(C, N)`` rows, and this was half of the compressor's step (``benchmarks/vector_bench.py``).
        """
        ang = self._xi[:, 0, :] * dtheta  # (Q, N)
        cas, sas = np.cos(ang), np.sin(ang)
        terms = []
        for ca, sa, a, wq in zip(cas, sas, ang, self._wq[:, 0, :]):
            cos_q = cos_psi * ca - sin_psi * sa  # (C, N)
            sin_q = sin_psi * ca + cos_psi * sa
            mq = _pick(a <= dist, m, m_second)
            p_q = self._pressure(g, mq, v_off + k * cos_q)
            terms.append(wq * np.abs(self._axial_force(p_q, rt, cos_q, sin_q, w, wdot)))
        total = terms[0]
        for term in terms[1:]:
            total = total + term
        return self._sum(total)

    def _pressure(self, g: _Gas, m: Array, v: Array) -> Array:
        """:func:`.kernel.pressure`: ``C (v/m)^-gamma`` inside the valve pressures."""
        return np.minimum(np.maximum(g.C * (v / m) ** g.ng, g.p_l), g.p_r)

    def _axial_force(self, p: Array, rt: Array, cos_psi: Array, sin_psi: Array, w: Array, wdot: Array) -> Array:
        """:func:`.kernel.axial_force`: ``A_p (p - p_cc) + m_p r tan (w^2 cos + w' sin)``."""
        inertia = self._mp * rt * (w * w * cos_psi + wdot * sin_psi)
        return self._area * (p - self._p_cc) + inertia

    def _mean_inertia(self, theta: Array, dtheta: Array, rt: Array, w: Array, wdot: Array, cd: Array,
                      sd: Array) -> Array:
        """:func:`.kernel.mean_inertia_torque` in the closed form of :mod:`.fast` (the second harmonic
        ``sum exp(2 j psi_i)`` vanishes for three or more equally spaced pistons)."""
        mp_rt2 = self._mp * rt * rt
        half_n = 0.5 * self._cylinders
        if not self._s2.any():
            return mp_rt2 * (wdot * half_n)
        with np.errstate(divide="ignore", invalid="ignore"):
            e_re = sd * cd / dtheta
            e_im = sd * sd / dtheta
        c2, s2t = np.cos(2.0 * theta), np.sin(2.0 * theta)
        h_re = self._s2 * (c2 * e_re - s2t * e_im)
        h_im = self._s2 * (c2 * e_im + s2t * e_re)
        harmonic = mp_rt2 * (0.5 * w * w * h_im + wdot * (half_n - 0.5 * h_re))
        return np.where(self._s2 > 0.0, harmonic, mp_rt2 * (wdot * half_n))

    # -- blow-by -----------------------------------------------------------

    def _leak(self, g: _Gas, mass: Array, theta: Array, v_off: Array, k: Array, h: float,
              moving: Array) -> tuple[Array, Array]:
        """:func:`.leakage.leak` where the shaft turned, :func:`.leakage.leak_exact` where it stood."""
        K = self._conductance
        if not (K > 0.0).any() or h <= 0.0:
            return mass, np.zeros(self.n)
        ct, st = np.cos(theta), np.sin(theta)
        v = v_off + k * (ct * self._cos_phi + st * self._sin_phi)
        p_cc = self._p_cc
        # turning: the explicit update
        # the discharge valve open (V / m <= v_r) is the polytrope at or above its pressure (the same
        # comparison but for the rounding at the boundary, where both are p_r)
        p = np.minimum(g.C * (v / mass) ** g.ng, g.C * g.v_r ** g.ng)
        dm = mass * (K * h) * (p - p_cc) / v
        shut = mass * g.v_l > v * _OPEN  # else the suction valve is open: m on its limit V / v_l
        turned = mass - dm * shut
        compressing = st * self._cos_phi - ct * self._sin_phi >= 0.0
        lost = np.where(moving & (K > 0.0), self._sum(dm * (shut & (dm > 0.0) & compressing)), 0.0)
        out = turned if moving.all() else self._leak_still(mass, v, turned, moving, h)
        return (out if self._all_leak else np.where(K > 0.0, out, mass)), lost

    def _leak_still(self, mass: Array, v: Array, turned: Array, moving: Array, h: float) -> Array:
        """:func:`.leakage.leak_exact` (the exact logistic) for the shafts at rest."""
        g, K, p_cc = self._gamma, self._conductance, self._p_cc
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            p = self._C * (v / mass) ** (-g)
            a = g * K / v
            rate = np.where(p_cc > 0.0, a * p_cc, a)
            relaxed = np.where(
                p_cc <= 0.0, p / (1.0 + rate * p * h), p_cc / (1.0 - (1.0 - p_cc / p) * np.exp(-rate * h))
            )
            still = np.where(p == p_cc, mass, mass * (relaxed / p) ** (1.0 / g))
        return np.where(moving, turned, still)

    # -- control -----------------------------------------------------------

    def stroke_limit(self, torque_limit_nm: Array, shaft_speed: Array) -> Array:
        """:meth:`Compressor.stroke_limit` per compressor."""
        if not (torque_limit_nm < self._table_max).any():  # no limit below the largest table torque: full stroke
            return np.ones(self.n)
        rows = np.arange(self.n)
        top = self._table_top
        nrow = self._table.shape[1]
        f = np.minimum(np.maximum(shaft_speed, 0.0), top) / top * (nrow - 1)
        j = np.minimum(f.astype(int), nrow - 2)
        frac = (f - j)[:, None]
        a, b = self._table[rows, j], self._table[rows, j + 1]
        row = a + frac * (b - a)
        lim = torque_limit_nm
        i = np.clip(np.sum(row <= lim[:, None], axis=1), 1, row.shape[1] - 1)
        t0, t1 = row[rows, i - 1], row[rows, i]
        s0, s1 = self._stroke_grid[rows, i - 1], self._stroke_grid[rows, i]
        with np.errstate(invalid="ignore", divide="ignore"):
            inner = np.where(t1 > t0, s0 + (s1 - s0) * (lim - t0) / (t1 - t0), s0)
        out = np.where(lim <= row[:, 0], 0.0, inner)
        return np.where(~(lim < self._table_max) | (lim >= row[:, -1]), 1.0, out)

    def _stroke_of_duty(self, duty: Array) -> Array:
        """:meth:`Compressor.stroke_of_duty` per compressor (kept while the duties stay the same)."""
        last, stroke = self._duty_cache
        if not np.array_equal(last, duty):
            stroke = _interp_held(self._duty, self._stroke, duty)
            self._duty_cache = (np.array(duty, dtype=float), stroke)
        return stroke

    def _clutch(
        self, h: float, was_locked: Array, w_p: Array, a_p: Array, t_load: Array, clutch: Array, w_s: Array,
    ) -> tuple[Array, Array, Array]:
        """The clutch after the step: shaft speed, locked, pulley torque (:meth:`Compressor.step`'s branches)."""
        t_cap = clutch * self._clutch_cap
        j_s = self._j_s
        t_req = t_load + j_s * a_p
        stays = was_locked & (clutch > 0.0) & (np.abs(t_req) <= t_cap)
        slip = w_p - w_s
        t_cl = np.where(slip > 0.0, t_cap, np.where(slip < 0.0, -t_cap, np.maximum(-t_cap, np.minimum(t_cap, t_load))))
        w_next = w_s + h * (t_cl - t_load) / j_s
        w_next = np.where((w_next <= 0.0) | ((w_s == 0.0) & (clutch == 0.0)), 0.0, w_next)
        crossed = ((slip >= 0.0) != (w_p - w_next > 0.0)) | (slip == 0.0)
        relock = (clutch > 0.0) & crossed & (np.abs(t_load) <= t_cap) & (w_p > 0.0)
        locked = stays | relock
        w_next = np.where(locked, w_p, w_next)
        return w_next, locked, np.where(stays, t_req, t_cl)

    # -- step --------------------------------------------------------------

    def step(
        self, h: float, x: VectorCompressorState, u: Mapping[str, Array], shaft_speed_rad_s: Array
    ) -> tuple[VectorCompressorState, dict[str, Array]]:
        """:meth:`Compressor.step` (hil) for every compressor; ``u`` holds the inputs and ``SHAFT_ACCEL``."""
        w_p = shaft_speed_rad_s
        a_p = u[SHAFT_ACCEL]
        theta, mass, alpha, w_shaft, clutch, was_locked, integ = x
        dc = h / self._clutch_s
        clutch = np.where(u["ac_clutch"] >= 0.5, clutch + dc, clutch - dc)
        clutch = np.minimum(np.maximum(clutch, 0.0), 1.0)
        w_s = np.where(was_locked, w_p, w_shaft)
        wdot = np.where(was_locked, a_p, 0.0)
        dtheta = w_s * h
        tan_a = np.tan(alpha)
        q = tan_a * w_s
        q = q * q
        drop = self._suction_k * q
        p_le = self._p_l - np.minimum(drop, self._drop_cap)
        p_re = self._p_r + self._discharge_k * q
        g1 = 1.0 / self._gamma
        v_l = (self._C / p_le) ** g1
        v_r = (self._C / p_re) ** g1
        g = _Gas(self._C, -self._gamma, 1.0 - self._gamma, p_le, p_re, v_l, v_r)
        mass, t_load, discharged, indicated = self._sweep(theta, dtheta, mass, tan_a, alpha, w_s, wdot, g)
        k = self._ar * tan_a
        v_off = np.where(self._fixed_tdc, self._vc + k, self._v_off_centre)
        theta_next = (theta + dtheta) % TWO_PI
        mass, lost = self._leak(g, mass, theta_next, v_off, k, h, dtheta > 0.0)
        w_next, locked, t_pulley = self._clutch(h, was_locked, w_p, a_p, t_load, clutch, w_s)
        m_d = (v_off + k) / v_l - (v_off - k) / v_r
        mdot = np.maximum(self._cylinders * np.maximum(m_d, 0.0) * w_s / TWO_PI - lost / h, 0.0)
        limit = self.stroke_limit(u["ac_torque_limit_nm"], w_s)
        err = u["ac_cooling_demand"] - mdot / self._max_flow
        integ_run = np.maximum(0.0, np.minimum(limit, integ + self._ki * err * h))
        integ = np.where(self._internal & was_locked, integ_run, integ)
        cmd = np.where(self._internal, np.maximum(0.0, self._kp * err + integ), self._stroke_of_duty(u["ac_duty"]))
        cmd = np.minimum(np.minimum(cmd, limit), 1.0)
        alpha_cmd = np.arctan(cmd * self._tan_max)
        if self._decay_h != h:
            self._decay_h = h
            self._decay = -np.expm1(-h / self._swash_tau)
        alpha_next = alpha + self._decay * (alpha_cmd - alpha)
        if self._masked:
            mass = np.where(self._active, mass, 1.0)
        x_next = VectorCompressorState(theta_next, mass, alpha_next, w_next, clutch, locked, integ)
        y = {
            "ac_torque_nm": t_pulley,
            "ac_swash_angle_deg": np.degrees(alpha),
            "ac_mass_flow_kg_s": mdot,
            "ac_indicated_power_w": indicated / h,
            "ac_cooling_capacity_w": mdot * self._enthalpy,
            "ac_shaft_speed_rpm": w_s * RAD_S_TO_RPM,
            "ac_stroke": tan_a / self._tan_max,
            "ac_stroke_command": cmd,
            "ac_discharge_flow_kg_s": discharged / h,
        }
        return x_next, y
