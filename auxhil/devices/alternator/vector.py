"""The hil electrical system (:class:`~auxhil.devices.alternator.model.AlternatorModel`) for ``N`` plants at once.

Every parameter and state is an array over the ``N`` plants (a sweep's
points); one :meth:`VectorAlternatorHil.step` advances them all with numpy.
The arithmetic is the hil branch of :meth:`AlternatorModel.step` operation for
operation, in the same order:

* the regulator (:class:`~auxhil.devices.alternator.regulator.Regulator`): its
  state machine (LIN timeout fallback, set-point quantisation and clamp
  counting, excitation limit, pre-excitation, LRC ramp, conditional
  integration, electrical flag) as masks over the plants;
* the duty-averaged field, the bridge map's bilinear cell lookup per plant
  (:class:`~auxhil.devices.alternator.hilmap.CycleAverager`; plants whose
  parameters need different maps index one stacked table of cells), zero
  below cut-in;
* the B+ node by backward Euler, the loads, the battery's charge counting and
  its slow steps every ``battery.step_s`` (per plant), the OCV table;
* the iron, stray and mechanical losses and the three thermal nodes, from
  which the winding resistances follow.

numpy's ``log``, ``sqrt``, ``tanh``, ``exp`` and ``**`` may differ from
``math``'s in the last bit, and that bit propagates, so the results agree with
``N`` scalar models to ``rtol = 1e-12`` rather than bit for bit
(``tests/devices/alternator/test_vector_alternator.py``).  The constants are
taken from each plant's parameter sections (and the public
:attr:`IronLoss.constants` and :func:`bridge_map`), as the scalar model takes
them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import ClassVar, NamedTuple

import numpy as np

from auxhil.devices.alternator.battery import AS_PER_AH, initial_battery, source_voltage
from auxhil.devices.alternator.hilmap import A_CUT_IN, BridgeMap
from auxhil.devices.alternator.losses import IronLoss
from auxhil.devices.alternator.mapstore import bridge_map
from auxhil.devices.alternator.model import AlternatorModel, ElectricalParams
from auxhil.devices.alternator.regulator import initial_regulator
from auxhil.devices.alternator.thermal import FAN_EXPONENT
from auxhil.errors import ModelError
from auxhil.signals import RAD_S_TO_RPM, RPM_TO_RAD_S

Array = np.ndarray

#: the rows of :attr:`VectorAlternatorState.x`, one per state variable of the hil model
ROWS: tuple[str, ...] = (
    "i_f", "v_dc",  # field current, A; B+ voltage, V
    "v_meas", "integral", "duty", "electrical_s", "clamps", "last_request_v",  # the regulator's state
    "soc", "v_rc", "charge_c", "elapsed_s", "ocv",  # the battery's, and OCV(soc) (a function of soc, kept)
    "t_s", "t_r", "t_d",  # stator, rotor, rectifier temperature, C
)
(I_F, V_DC, V_MEAS, INTEGRAL, DUTY, ELECTRICAL_S, CLAMPS, LAST_REQUEST, SOC, V_RC, CHARGE, ELAPSED, OCV,
 T_S, T_R, T_D) = range(len(ROWS))


class VectorAlternatorState(NamedTuple):
    """The hil :class:`~auxhil.devices.alternator.model.AlternatorState` of ``N`` plants."""

    #: base steps taken (the battery's slow steps fall on its divider)
    tick: int
    #: one row per name of :data:`ROWS`, shape (len(ROWS), N)
    x: Array


def _arr(values: Sequence[float]) -> Array:
    return np.array(values, dtype=float)


class _Maps(NamedTuple):
    """The bridge maps of the plants stacked: every map's cells in one table, per plant its map's grid."""

    #: (cells, 8): per cell ``(G, dG along b, G at i+1, its dG, H, dH, H at i+1, its dH)`` (BridgeMap.cells)
    cells: Array
    #: per plant: index of its map's first cell, its cells per row (n_b - 1), grid steps and bounds
    offset: Array
    stride: Array
    x_step: Array
    y0: Array
    y_step: Array
    top: Array
    j_top: Array


def _stack_maps(maps: Sequence[BridgeMap]) -> _Maps:
    first: dict[tuple[float | int, ...], int] = {}
    blocks: list[Array] = []
    size = 0
    for m in maps:
        if m.key not in first:
            block = np.array(m.cells, dtype=float).reshape(-1, 8)
            first[m.key] = size
            size += len(block)
            blocks.append(block)
    return _Maps(
        np.concatenate(blocks), np.array([first[m.key] for m in maps]), np.array([m.n_b - 1 for m in maps]),
        _arr([m.x_step for m in maps]), _arr([m.y0 for m in maps]), _arr([m.y_step for m in maps]),
        _arr([m.n_a - 1 for m in maps]), _arr([m.n_b - 1 for m in maps]),
    )


class VectorAlternatorHil:
    """``N`` hil electrical systems: ``x_next, y = step(h, x, u, shaft_speed)`` with arrays of shape ``(N,)``."""

    name: ClassVar[str] = AlternatorModel.name
    belt_key: ClassVar[str] = AlternatorModel.belt_key
    inputs: ClassVar[tuple[str, ...]] = AlternatorModel.inputs
    outputs: ClassVar[Mapping[str, str]] = AlternatorModel.outputs
    torque_output: ClassVar[str] = AlternatorModel.torque_output

    def __init__(self, params: Sequence[ElectricalParams], omega_m_max: Sequence[float]) -> None:
        if len(params) == 0 or len(params) != len(omega_m_max):
            raise ModelError(f"expected one rotor speed limit per plant, at least one, but got {len(params)} "
                             f"parameter sets and {len(omega_m_max)} speeds")
        self.n = n = len(params)
        self.params = list(params)
        mps = [p.machine for p in params]
        self.inertia_kg_m2 = _arr([mp.inertia_kg_m2 for mp in mps])
        self._maps = _stack_maps([bridge_map(mp, w) for mp, w in zip(mps, omega_m_max)])
        self._init_machine(params)
        self._init_regulator(params)
        self._init_battery(params)
        x0 = np.empty((len(ROWS), n))
        for k, p in enumerate(params):
            bat = initial_battery(p.battery)
            v0 = source_voltage(p.battery, bat)
            reg = initial_regulator(p.regulator, v0)
            t0 = p.machine.initial_temp_c
            x0[:, k] = (0.0, v0, reg.v_meas, reg.integral, reg.duty, reg.electrical_s, reg.clamps,
                        reg.last_request_v, bat.soc, bat.v_rc, bat.charge_c, bat.elapsed_s,
                        p.battery.ocv(bat.soc), t0, t0, t0)
        self._x0 = x0
        #: memo of the step length: (h, per-plant constants of h) (:meth:`_per_h`)
        self._h_memo: tuple[float, tuple[Array, ...]] = (math.nan, ())

    def _init_machine(self, params: Sequence[ElectricalParams]) -> None:
        mps = [p.machine for p in params]
        ths = [mp.thermal for mp in mps]
        self._pole_pairs = _arr([mp.pole_pairs for mp in mps])
        self._vd2 = _arr([2.0 * mp.diode_forward_drop_v for mp in mps])
        self._phase_l = _arr([mp.phase_inductance_h for mp in mps])
        self._mutual_h = _arr([mp.mutual_inductance_h for mp in mps])
        self._rotor_r = _arr([mp.rotor_resistance_ohm for mp in mps])
        self._rotor_l = _arr([mp.rotor_inductance_h for mp in mps])
        self._fw_drop = _arr([mp.freewheel_diode_drop_v for mp in mps])
        self._c_link = _arr([mp.dc_link_capacitance_f for mp in mps])
        self._stator_r = _arr([mp.stator_resistance_ohm for mp in mps])
        self._alpha_cu = _arr([th.copper_temp_coefficient_per_k if th is not None else 0.0 for th in ths])
        self._t_ref = _arr([th.reference_temp_c if th is not None else 20.0 for th in ths])
        self._inv_cs = _arr([1.0 / th.stator_heat_capacity_j_k if th is not None else 0.0 for th in ths])
        self._inv_cr = _arr([1.0 / th.rotor_heat_capacity_j_k if th is not None else 0.0 for th in ths])
        self._inv_cd = _arr([1.0 / th.diode_heat_capacity_j_k if th is not None else 0.0 for th in ths])
        self._g_sr = _arr([th.stator_rotor_conductance_w_k if th is not None else 0.0 for th in ths])
        #: conductances to ambient G = G_still + G_fan x^FAN_EXPONENT, x = w / w_ref (0 without a thermal section)
        self._fan_w = _arr([th.fan_reference_speed_rpm * RPM_TO_RAD_S if th is not None else 1.0 for th in ths])
        self._g_still = [_arr([getattr(th, f"{node}_still_conductance_w_k") if th is not None else 0.0
                               for th in ths]) for node in ("stator", "rotor", "diode")]
        self._g_fan = [_arr([getattr(th, f"{node}_fan_conductance_w_k") if th is not None else 0.0
                             for th in ths]) for node in ("stator", "rotor", "diode")]
        iron = np.array([IronLoss(mp.losses, mp.pole_pairs, mp.friction_smoothing_rad_s).constants for mp in mps])
        self._inv_na, self._steinmetz, self._k_hyst, self._k_eddy, self._k_stray = iron.T.copy()
        isat = [mp.field_saturation_current_a for mp in mps]
        self._inv_isat = _arr([0.0 if i is None else 1.0 / i for i in isat])
        self._saturates = self._inv_isat != 0.0
        self._sat_n = _arr([mp.field_saturation_exponent for mp in mps])
        self._sat_inv_n = _arr([1.0 / mp.field_saturation_exponent for mp in mps])
        self._friction_nm = _arr([mp.friction_torque_nm for mp in mps])
        self._friction_w = _arr([mp.friction_smoothing_rad_s for mp in mps])
        self._windage = _arr([mp.windage_coefficient_nm_s2 for mp in mps])
        self._load_floor = _arr([p.loads.voltage_floor_v for p in params])
        self._load_floor_sq = _arr([p.loads.voltage_floor_v * p.loads.voltage_floor_v for p in params])

    def _init_regulator(self, params: Sequence[ElectricalParams]) -> None:
        rps = [p.regulator for p in params]
        self._lin_timeout = _arr([r.lin_timeout_s for r in rps])
        self._v_filter_s = [r.voltage_filter_s for r in rps]
        self._kp = _arr([r.proportional_gain_per_v for r in rps])
        self._ki = _arr([r.integral_gain_per_v_s for r in rps])
        self._exc_gain = _arr([r.exc_limit_gain_per_a for r in rps])
        self._preexc = _arr([r.preexcitation_duty for r in rps])
        self._mech_rpm = _arr([r.mechanical_flag_rotor_rpm for r in rps])
        self._el_margin = _arr([r.electrical_flag_margin_v for r in rps])
        self._el_delay = _arr([r.electrical_flag_delay_s for r in rps])
        self._default_setpoint = _arr([r.default_setpoint_v for r in rps])
        self._default_lrc = _arr([r.default_lrc_s for r in rps])
        self._default_cutoff = _arr([r.default_lrc_cutoff_rotor_rpm for r in rps])
        self._default_limit = _arr([r.default_exc_limit_a for r in rps])
        self._sp_step = _arr([r.setpoint_step_v for r in rps])
        self._sp_min = _arr([r.setpoint_min_v for r in rps])
        self._sp_max = _arr([r.setpoint_max_v for r in rps])

    def _init_battery(self, params: Sequence[ElectricalParams]) -> None:
        bps = [p.battery for p in params]
        self._battery_step_s = [b.step_s for b in bps]
        self._r0 = _arr([b.series_resistance_ohm for b in bps])
        self._g0 = _arr([1.0 / b.series_resistance_ohm for b in bps])
        self._g0_half = _arr([0.5 / b.series_resistance_ohm for b in bps])
        self._q_as = _arr([b.capacity_ah * AS_PER_AH for b in bps])
        self._r1_charge = _arr([b.polarization_charge_ohm for b in bps])
        self._r1_discharge = _arr([b.polarization_discharge_ohm for b in bps])
        self._tau = _arr([b.polarization_time_constant_s for b in bps])
        # the OCV tables padded to one width: soc points with +inf, voltages with the last one
        width = max(len(b.ocv_soc) for b in bps)
        self._ocv_x = np.array([list(b.ocv_soc) + [math.inf] * (width - len(b.ocv_soc)) for b in bps])
        self._ocv_y = np.array([list(b.ocv_v) + [b.ocv_v[-1]] * (width - len(b.ocv_v)) for b in bps])
        self._ocv_first = self._ocv_x[:, 0].copy()
        self._ocv_last = _arr([b.ocv_soc[-1] for b in bps])
        self._ocv_y_first = self._ocv_y[:, 0].copy()
        self._ocv_y_last = _arr([b.ocv_v[-1] for b in bps])

    # -- state ---------------------------------------------------------------

    def initial_state(self) -> VectorAlternatorState:
        return VectorAlternatorState(0, self._x0.copy())

    def idle_outputs(self) -> dict[str, Array]:
        return {name: np.zeros(self.n) for name in self.outputs}

    def finite(self, x: VectorAlternatorState) -> Array:
        """Per plant: every number of its state is finite, (N,) bool."""
        return np.isfinite(x.x).all(axis=0)

    def reset_where(self, bad: Array, x: VectorAlternatorState) -> VectorAlternatorState:
        """``x`` with the plants flagged ``bad`` back at their initial state."""
        return VectorAlternatorState(x.tick, np.where(bad, self._x0, x.x))

    # -- the parts -----------------------------------------------------------

    def _per_h(self, h: float) -> tuple[Array, ...]:
        """What depends on the step alone: the regulator's filter gain, C/h, C/h + 1/R0, C/h + 0.5/R0 and the
        battery's divider (math.exp per plant, as the scalar regulator's)."""
        memo = self._h_memo
        if memo[0] != h:
            alpha = _arr([1.0 - math.exp(-h / s) for s in self._v_filter_s])
            c_h = self._c_link / h
            # AlternatorModel.battery_schedule(h).divider per plant
            divider = np.array([max(1, round(s / h)) for s in self._battery_step_s])
            memo = (h, (alpha, c_h, c_h + self._g0, c_h + self._g0_half, divider))
            self._h_memo = memo
        return memo[1]

    def _setpoint(self, x: Array, u: Mapping[str, Array]) -> tuple[Array, ...]:
        """The set point, LRC, cut-off and limit in force; the clamp count and the request kept
        (:meth:`Regulator.step`'s LIN part and :meth:`RegulatorParams.quantise`)."""
        request = u["alternator_setpoint_v"]
        last = x[LAST_REQUEST]
        timeout = u["alternator_lin_age_s"] > self._lin_timeout
        fallback = timeout | ~np.isfinite(request)
        lo, hi = self._sp_min, self._sp_max
        with np.errstate(invalid="ignore"):
            q = np.round(request / self._sp_step) * self._sp_step
            below = q < lo - 1e-9
            above = q > hi + 1e-9
        q = np.where(below, lo, np.where(above, hi, np.minimum(np.maximum(q, lo), hi)))
        new_clamp = (below | above) & (request != last) & ~fallback
        if not fallback.any():  # every plant on its LIN values (the masks below would keep them all)
            return (q, u["alternator_lrc_s"], u["alternator_lrc_cutoff_rpm"], u["alternator_exc_limit_a"],
                    x[CLAMPS] + new_clamp, request, timeout)
        return (
            np.where(fallback, self._default_setpoint, q),
            np.where(fallback, self._default_lrc, u["alternator_lrc_s"]),
            np.where(fallback, self._default_cutoff, u["alternator_lrc_cutoff_rpm"]),
            np.where(fallback, self._default_limit, u["alternator_exc_limit_a"]),
            x[CLAMPS] + new_clamp,
            np.where(fallback, last, request),
            timeout,
        )

    def _regulate(self, h: float, x: Array, u: Mapping[str, Array], w: Array, r_f: Array, alpha: Array
                  ) -> tuple[Array, ...]:
        """:meth:`Regulator.step` for every plant: ``(v_meas, integral, duty, electrical_s, clamps, request,
        set point, flag_el, flag_mech, flag_lin, flag_exc)``."""
        v_set, lrc, cutoff, limit, clamps, request, timeout = self._setpoint(x, u)
        v_bplus = x[V_DC]
        i_f = x[I_F]
        duty0 = x[DUTY]
        v_meas = x[V_MEAS] + alpha * (v_bplus - x[V_MEAS])
        err = v_set - v_meas
        raw = self._kp * err + x[INTEGRAL]
        rotor_rpm = w * RAD_S_TO_RPM
        fw = self._fw_drop
        v_on = np.maximum(v_bplus, 0.1)  # v if v > 0.1 else 0.1 (v is finite: the guard resets others)
        r_field = r_f if (r_f > 0.0).all() else np.where(r_f > 0.0, r_f, self._rotor_r)
        cap = (limit * r_field + fw) / (v_on + fw)
        over = i_f > limit
        if over.any():
            cap = np.where(over, cap - self._exc_gain * (i_f - limit), cap)
        cap = np.maximum(cap, 0.0)  # 0 if cap < 0 else cap (cap is finite)
        exc_limited = cap < 1.0
        ceiling = np.where(exc_limited, cap, 1.0)
        standstill = rotor_rpm < self._mech_rpm
        ceiling = np.where(standstill & (self._preexc < ceiling), self._preexc, ceiling)
        ramping = (lrc > 0.0) & (rotor_rpm < cutoff)
        ramp = duty0 + h / np.where(lrc > 0.0, lrc, 1.0)
        upper = np.where(ramping & (ramp < ceiling), ramp, ceiling)
        duty = np.where(upper < raw, upper, raw)
        duty = np.where(duty < 0.0, 0.0, duty)
        hold = ((duty < raw) & (err > 0.0)) | ((duty > raw) & (err < 0.0))
        integral = x[INTEGRAL] + self._ki * err * h
        integral = np.where(integral < 0.0, 0.0, np.where(integral > 1.0, 1.0, integral))
        integral = np.where(hold, x[INTEGRAL], integral)
        counting = (duty >= ceiling - 1e-6) & (err > self._el_margin) & ~standstill
        electrical_s = np.where(counting, x[ELECTRICAL_S] + h, 0.0)
        flag_el = (electrical_s >= self._el_delay) & (electrical_s > 0.0)
        flag_exc = exc_limited & (duty >= cap - 1e-6)
        return (v_meas, integral, duty, electrical_s, clamps, request, v_set,
                flag_el * 1.0, standstill * 1.0, timeout * 1.0, flag_exc * 1.0)

    def _bridge(self, w: Array, psi: Array, v_dc: Array, r_s: Array) -> tuple[Array, Array, Array]:
        """:meth:`CycleAverager.average` for every plant: ``(I_dc, P_cu, dI_dc/dV_dc)``, zero below cut-in."""
        m = self._maps
        omega_e = self._pole_pairs * w
        v_b = v_dc + self._vd2
        a = omega_e * psi / np.where(v_b > 0.0, v_b, 1.0)
        on = (omega_e > 0.0) & (psi > 0.0) & (v_b > 0.0) & (a > A_CUT_IN)
        if not on.any():
            zero = np.zeros(self.n)
            return zero, zero, zero
        every = bool(on.all())
        if not every:
            big = np.where(on, 1.0, 2.0)  # off plants look up a cell they do not use
            a = np.where(on, a, big)
            omega_e = np.where(on, omega_e, big)
        y = (np.log(r_s) - np.log(omega_e * self._phase_l) - m.y0) / m.y_step
        inside_b = (y > 0.0) & (y < m.j_top)
        j = np.where(inside_b, np.floor(y), np.where(y <= 0.0, 0.0, m.j_top - 1.0))
        fy = np.where(inside_b, y - j, np.where(y <= 0.0, 0.0, 1.0))
        sq = np.sqrt(np.log(a / A_CUT_IN))
        xg = sq / m.x_step
        outside = xg >= m.top
        i = np.where(outside, m.top - 1.0, np.floor(xg))
        fx = np.where(outside, 1.0, xg - i)
        g00, dg0, g10, dg1, h00, dh0, h10, dh1 = m.cells[(m.offset + i.astype(np.intp) * m.stride
                                                         + j.astype(np.intp))].T
        ga = g00 + fy * dg0
        gb = g10 + fy * dg1
        ha = h00 + fy * dh0
        hb = h10 + fy * dh1
        slope = np.where(outside | (sq <= 0.0), 0.0, (gb - ga) / m.x_step / (2.0 * sq))
        g = ga + fx * (gb - ga)
        hh = ha + fx * (hb - ha)
        scale = psi / self._phase_l
        if not every:
            scale = np.where(on, scale, 0.0)
            v_b = np.where(on, v_b, 1.0)
        return scale * g, r_s * scale * scale * hh, -scale * slope / v_b

    def _ocv(self, soc: Array) -> Array:
        """:meth:`BatteryParams.ocv` for every plant: linear between the table's points, held outside."""
        xs, ys = self._ocv_x, self._ocv_y
        k = (xs <= soc[:, None]).sum(axis=1)
        k = np.clip(k, 1, xs.shape[1] - 1)[:, None]
        x0 = np.take_along_axis(xs, k - 1, axis=1)[:, 0]
        x1 = np.take_along_axis(xs, k, axis=1)[:, 0]
        y0 = np.take_along_axis(ys, k - 1, axis=1)[:, 0]
        y1 = np.take_along_axis(ys, k, axis=1)[:, 0]
        with np.errstate(invalid="ignore", divide="ignore"):
            inner = y0 + (y1 - y0) * (soc - x0) / (x1 - x0)
        return np.where(soc <= self._ocv_first, self._ocv_y_first,
                        np.where(soc >= self._ocv_last, self._ocv_y_last, inner))

    def _slow_step(self, due: Array, soc: Array, v_rc: Array, charge: Array, elapsed: Array) -> tuple[Array, ...]:
        """:func:`battery.slow_step` for the plants ``due``: ``(soc, v_rc, charge, elapsed, ocv)``."""
        run = due & (elapsed > 0.0)
        span = np.where(run, elapsed, 1.0)
        new_soc = soc + charge / self._q_as
        new_soc = np.where(new_soc < 0.0, 0.0, np.where(new_soc > 1.0, 1.0, new_soc))
        i_mean = charge / span
        target = np.where(i_mean >= 0.0, self._r1_charge, self._r1_discharge) * i_mean
        new_v_rc = target + (v_rc - target) * np.exp(-span / self._tau)
        soc = np.where(run, new_soc, soc)
        return (soc, np.where(run, new_v_rc, v_rc), np.where(run, 0.0, charge), np.where(run, 0.0, elapsed),
                self._ocv(soc))

    def _loads(self, power: Array, v_dc: Array) -> tuple[Array, Array]:
        """The loads' current and its conductance dI/dV: constant power above the voltage floor, a
        resistance below it, nothing without demand (:func:`.loads.load_current`)."""
        above = v_dc >= self._load_floor
        drawing = power > 0.0
        if above.all() and drawing.all():
            i_load = power / v_dc
            return i_load, -i_load / v_dc
        v_safe = np.where(above, v_dc, 1.0)
        i_above = power / v_safe
        g_floor = power / self._load_floor_sq
        g_load = np.where(above, -i_above / v_safe, g_floor)
        i_load = np.where(above, i_above, np.where(v_dc > 0.0, g_floor * v_dc, 0.0))
        return np.where(drawing, i_load, 0.0), np.where(drawing, g_load, 0.0)

    def _speed_terms(self, w: Array) -> tuple[Array, Array, Array, Array, Array]:
        """``(T_friction, tanh(w / w_s), G_s, G_r, G_d)`` at rotor speed ``w`` (>= 0)."""
        fade = np.tanh(w / self._friction_w)
        fan = (w / self._fan_w) ** FAN_EXPONENT
        g_s, g_r, g_d = (still + g * fan for still, g in zip(self._g_still, self._g_fan))
        return self._friction_nm * fade + self._windage * w * w, fade, g_s, g_r, g_d

    # -- step ----------------------------------------------------------------

    def step(self, h: float, x: VectorAlternatorState, u: Mapping[str, Array], shaft_speed_rad_s: Array
             ) -> tuple[VectorAlternatorState, dict[str, Array]]:
        s = x.x
        w = np.where(shaft_speed_rad_s > 0.0, shaft_speed_rad_s, 0.0)
        i_f, v_dc, t_s, t_r, t_d = s[I_F], s[V_DC], s[T_S], s[T_R], s[T_D]
        r_s = self._stator_r * (1.0 + self._alpha_cu * (t_s - self._t_ref))
        r_f = self._rotor_r * (1.0 + self._alpha_cu * (t_r - self._t_ref))
        e_batt = s[OCV] + s[V_RC]
        alpha, c_h, c_h_g0, c_h_g0_half, divider = self._per_h(h)
        reg = self._regulate(h, s, u, w, r_f, alpha)
        duty = reg[2]
        psi = self._mutual_h * i_f
        sat = self._saturates & (i_f > 0.0)
        if sat.any():
            psi = np.where(sat, psi / (1.0 + (i_f * self._inv_isat) ** self._sat_n) ** self._sat_inv_n, psi)
        # duty-averaged field voltage
        u_f = duty * v_dc
        conducting = i_f > 0.0
        fw_u = u_f - (1.0 - duty) * self._fw_drop
        u_f = fw_u if conducting.all() else np.where(conducting, fw_u, u_f)
        i_f_next = i_f + h * (u_f - r_f * i_f) / self._rotor_l
        i_f_next = np.where(i_f_next > 0.0, i_f_next, 0.0)
        i_supply = duty * i_f
        i_bridge, p_cu, g_bridge = self._bridge(w, psi, v_dc, r_s)
        current_sq = p_cu / r_s
        turning = w > 0.0
        if turning.all():
            torque_em = ((v_dc + self._vd2) * i_bridge + p_cu) / w
        else:
            torque_em = np.where(turning, ((v_dc + self._vd2) * i_bridge + p_cu) / np.where(turning, w, 1.0), 0.0)
        # B+ node: backward Euler, linearised bridge and loads
        i_load, g_load = self._loads(u["electrical_load_w"], v_dc)
        denom = c_h_g0 - g_bridge + g_load
        explicit = denom < c_h_g0_half  # a strongly negative load conductance: treat it explicitly
        if explicit.any():
            g_load = np.where(explicit, 0.0, g_load)
            denom = np.where(explicit, c_h_g0 - g_bridge, denom)
        v_next = (c_h * v_dc + i_bridge - g_bridge * v_dc - i_supply - i_load + g_load * v_dc + e_batt / self._r0
                  ) / denom
        v_next = np.where(v_next < 0.0, 0.0, v_next)
        i_batt = (v_next - e_batt) / self._r0
        battery: tuple[Array, ...] = (s[SOC], s[V_RC], s[CHARGE] + i_batt * h, s[ELAPSED] + h, s[OCV])
        due = x.tick % divider == 0
        if due.any():
            battery = self._slow_step(due, *battery[:4])
        friction_nm, fade, g_s, g_r, g_d = self._speed_terms(w)
        # iron and stray load losses as braking torques
        b = psi * self._inv_na
        t_fe = self._k_hyst * b**self._steinmetz * fade + self._k_eddy * b * b * w
        t_st = self._k_stray * current_sq
        torque = torque_em + friction_nm + t_fe + t_st
        p_fe = t_fe * w
        p_st = t_st * w
        p_fcu = r_f * i_f * i_f
        p_diode = self._vd2 * i_bridge
        # the three thermal nodes, explicit Euler
        t_a = u["underhood_temp_c"]
        q_sr = self._g_sr * (t_s - t_r)
        t_s_next = t_s + h * (p_cu + p_fe + p_st - g_s * (t_s - t_a) - q_sr) * self._inv_cs
        t_r_next = t_r + h * (p_fcu - g_r * (t_r - t_a) + q_sr) * self._inv_cr
        t_d_next = t_d + h * (p_diode - g_d * (t_d - t_a)) * self._inv_cd
        v_meas, integral, duty, electrical_s, clamps, request, v_set, flag_el, flag_mech, flag_lin, flag_exc = reg
        state = np.stack((i_f_next, v_next, v_meas, integral, duty, electrical_s, clamps, request, *battery,
                          t_s_next, t_r_next, t_d_next))
        y = {
            "alt_torque_nm": torque,
            "alt_current_a": i_bridge + g_bridge * (v_next - v_dc) - i_supply,
            "alt_exc_current_a": i_f_next,
            "alt_duty": duty,
            "alt_voltage_v": v_next,
            "battery_voltage_v": v_next,
            "battery_current_a": i_batt,
            "battery_soc": battery[0],
            "alt_stator_temp_c": t_s_next,
            "alt_rotor_temp_c": t_r_next,
            "alt_diode_temp_c": t_d_next,
            "alt_flag_electrical": flag_el,
            "alt_flag_mechanical": flag_mech,
            "alt_flag_lin_timeout": flag_lin,
            "alt_flag_exc_limit": flag_exc,
            "alt_setpoint_clamps": clamps,
            "alt_setpoint_active_v": v_set,
            "alt_load_current_a": i_load + g_load * (v_next - v_dc),
            "alt_stator_copper_loss_w": p_cu,
            "alt_field_copper_loss_w": p_fcu,
            "alt_iron_loss_w": p_fe,
            "alt_stray_loss_w": p_st,
            "alt_rectifier_loss_w": p_diode,
            "alt_mechanical_loss_w": friction_nm * w,
        }
        return VectorAlternatorState(x.tick + 1, state), y
