"""The plant: belt plus every device, stepped once per tick.

One direction only: named inputs in, one step, named outputs out.  The plant
owns the states; the models stay pure.  It also guards the interface:

* inputs are clamped to their physical range (``signals.INPUTS``) and a
  non-finite input falls back to its configured default; both are counted;
* a device whose state or outputs turn non-finite is reset to its initial
  state, counted and flagged, and publishes its idle outputs for that step:
  the other devices keep running and no NaN or infinity leaves the plant.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from math import isfinite
from typing import Final

from mypy_extensions import mypyc_attr

from auxhil.config import Config
from auxhil.errors import ModelError
from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED, DeviceModel, Fidelity, MultiRate, is_finite_state
from auxhil.plant.belt import Belt, BeltState
from auxhil.plant.coast import FreeShafts
from auxhil.signals import INPUTS, OUTPUTS, RAD_S_TO_RPM, InRangeInputs

LOG = logging.getLogger(__name__)

#: a device's whole state is checked for finiteness every this many ticks
#: (its outputs every tick): a non-finite state shows in the outputs long before.
#: Device ``i`` is checked on its runs ``n`` with ``(n + i) mod STATE_CHECK_TICKS == 0``: one at a time
STATE_CHECK_TICKS: Final = 16


@mypyc_attr(native_class=False)
@dataclass
class PlantCounters:
    """What the guards did, for diagnostics and ``SIM_Status``."""

    #: input name -> times it was clamped to its physical range
    clamped: dict[str, int] = field(default_factory=dict)
    #: input name -> times it was non-finite and replaced by its default
    non_finite_inputs: dict[str, int] = field(default_factory=dict)
    #: device name -> times it was reset after a non-finite state or output
    device_faults: dict[str, int] = field(default_factory=dict)
    #: device names faulted in the most recent step
    faulted_now: set[str] = field(default_factory=set)


@mypyc_attr(native_class=False)
class Plant:
    """Belt and devices at a fixed base step ``h`` (time is ``tick * h``)."""

    def __init__(self, config: Config, devices: list[DeviceModel], h: float, fidelity: Fidelity) -> None:
        if not (h > 0 and math.isfinite(h)):
            raise ModelError(f"expected a step > 0, but got {h!r}")
        self.config = config
        self.devices = devices
        self.h = h
        self.fidelity: Fidelity = fidelity
        self.belt = Belt(
            config.belt,
            tuple(config.belt.ratio(d.belt_key) for d in devices),
            tuple(d.inertia_kg_m2 for d in devices),
        )
        #: 0 with belt.inertia_enabled false: the devices see no shaft acceleration (no inertial torques)
        self._accel_gain = 1.0 if config.belt.inertia_enabled else 0.0
        self.schedules = [MultiRate.for_model(d, h) for d in devices]
        #: belt faults: per device the share of its speed lost in slip; free-running shafts after a break
        self.slip: tuple[float, ...] = tuple(0.0 for _ in devices)
        self.free_shafts: FreeShafts | None = None
        self._build_loop()
        self.defaults = config.inputs.as_dict()
        #: the defaults with the shaft inputs the step writes per device: a step's inputs are a copy
        #: of this, so that those writes do not grow the mapping
        self._u_blank = {**self.defaults, SHAFT_SPEED: 0.0, SHAFT_ACCEL: 0.0}
        self._limits = {name: (sig.minimum, sig.maximum) for name, sig in INPUTS.items()}
        self.counters = PlantCounters()
        names = ["time_s", "engine_speed_rpm", "crank_load_torque_nm"]
        extras: dict[str, str] = {}
        for d in devices:
            for name, unit in d.outputs.items():
                if name not in OUTPUTS:
                    extras[name] = unit
                names.append(name)
        self.extra_units = extras
        #: output names in the order of ``signals.OUTPUTS``, device extras after them
        self.output_names: tuple[str, ...] = tuple(
            [n for n in OUTPUTS if n in names] + [n for n in names if n not in OUTPUTS and n in extras]
        )
        self.reset()

    def _build_loop(self) -> None:
        # per device, for the step loop: (device, divider, substeps, schedule, speed ratio, torque ratio,
        # J * ratio, torque output, bound step) (the speed ratio differs from the torque ratio only while
        # the belt slips; the bound step saves a method lookup per device and step)
        self._loop = [
            (d, sched.divider, sched.substeps, sched, (1.0 - self.slip[i]) * self.belt.ratios[i],
             self.belt.ratios[i], self.belt.inertias[i] * self.belt.ratios[i], d.torque_output, d.step)
            for i, (d, sched) in enumerate(zip(self.devices, self.schedules))
        ]
        # a step's outputs start as a copy of this full-size mapping (its keys in the order of the
        # step's writes): the devices' outputs then fill it without the dict growing three times
        self._out_blank = dict.fromkeys(
            ["time_s", "engine_speed_rpm", *(name for d in self.devices for name in d.outputs), "crank_load_torque_nm"],
            0.0,
        )

    # -- faults (at a frame boundary; see auxhil.faults) ----------------------

    def replace_device(self, index: int, model: DeviceModel) -> None:
        """Step ``model`` instead of device ``index`` from the next step on, with that device's state kept."""
        self.devices[index] = model
        self.schedules[index] = MultiRate.for_model(model, self.h)
        if not math.isfinite(self.schedules[index].angle_rad):
            self._due[index] = -1
        elif self._due[index] < 0:  # from a fixed divider to its own step: from the next tick on
            self._due[index] = self.tick
        self._build_loop()

    def set_belt_fault(self, slip: tuple[float, ...], broken: bool) -> None:
        """Belt slip per device (share of speed lost, 0..1) and whether the belt is broken."""
        self.slip = tuple(slip)
        self._build_loop()
        if broken and self.free_shafts is None:
            w_crank, _ = self.belt.crank(self.belt_state, self.h, self.defaults["engine_speed_rpm"])
            if self._last_u is not None:
                w_crank, _ = self.belt.crank(self.belt_state, self.h, self._last_u["engine_speed_rpm"])
            self.free_shafts = FreeShafts([ratio * w_crank for (_, _, _, _, ratio, _, _, _, _) in self._loop])
        elif not broken:
            self.free_shafts = None

    # -- state -------------------------------------------------------------

    def reset(self) -> None:
        """Back to ``t = 0``: initial states, tick 0 (counters are kept)."""
        self.tick = 0
        #: per device the tick of its next run if its step is set by its speed, else -1 (its fixed divider)
        self._due = [0 if math.isfinite(s.angle_rad) else -1 for s in self.schedules]
        self.states = [d.initial_state() for d in self.devices]
        self.held: list[Mapping[str, float]] = [dict(d.idle_outputs()) for d in self.devices]
        self.belt_state: BeltState = self.belt.initial_state(self.defaults["engine_speed_rpm"])
        self._belt_started = False
        #: the completed inputs of the latest step (what :meth:`rehearse` runs on)
        self._last_u: dict[str, float] | None = None

    @property
    def time_s(self) -> float:
        return self.tick * self.h

    def unit_of(self, name: str) -> str:
        if name in OUTPUTS:
            return OUTPUTS[name].unit
        return self.extra_units[name]

    # -- inputs ------------------------------------------------------------

    def complete_inputs(self, given: Mapping[str, float]) -> dict[str, float]:
        """Defaults overlaid with ``given``, each clamped and finite (counted); the shaft inputs 0 until set."""
        u = self._u_blank.copy()
        if given.__class__ is InRangeInputs:  # checked where they were made (the bus decoder)
            u.update(given)
            return u
        limits = self._limits
        for name, value in given.items():
            try:
                lo, hi = limits[name]
            except KeyError:
                raise KeyError(f"expected a plant input name, but got {name!r}") from None
            v = float(value)
            if lo <= v <= hi:  # the fast path; NaN fails it, +inf passes only an unbounded input
                u[name] = v
                continue
            counters = self.counters
            if math.isnan(v) or (math.isinf(v) and not (v > 0 and math.isinf(hi))):
                counters.non_finite_inputs[name] = counters.non_finite_inputs.get(name, 0) + 1
                continue
            counters.clamped[name] = counters.clamped.get(name, 0) + 1
            u[name] = lo if v < lo else hi
        return u

    # -- stepping ----------------------------------------------------------

    def step(self, given: Mapping[str, float]) -> dict[str, float]:
        """One base step from ``t = tick * h`` with inputs ``given`` (partial is fine).

        Returns the outputs for this step, stamped ``time_s = t``.
        """
        u = self.complete_inputs(given)
        h = self.h
        tick = self.tick
        t = tick * h
        if not self._belt_started:
            self.belt_state = self.belt.initial_state(u["engine_speed_rpm"])
            self._belt_started = True
        w_crank, a_crank = self.belt.crank(self.belt_state, h, u["engine_speed_rpm"])
        if self.free_shafts is not None:
            return self._step_free(u, t, w_crank)
        out = self._out_blank.copy()
        out["time_s"] = t
        out["engine_speed_rpm"] = w_crank * RAD_S_TO_RPM
        own_torques: list[float] = []
        crank_load = 0.0
        faulted = self.counters.faulted_now
        if faulted:
            faulted.clear()
        # one input mapping for every device: models never mutate ``u``
        states = self.states
        held = self.held
        accel = a_crank * self._accel_gain
        due = self._due
        for i, (device, divider, substeps, sched, speed_ratio, ratio, j_ratio, torque_name, step) in enumerate(
            self._loop
        ):
            if tick % divider == 0 and tick >= due[i]:
                u[SHAFT_SPEED] = speed_ratio * w_crank
                u[SHAFT_ACCEL] = speed_ratio * accel
                x = states[i]
                if due[i] >= 0:  # a model at its own step, set by its speed (MultiRate.divider_at)
                    k = sched.divider_at(device.shaft_speed_rad_s(x, speed_ratio * w_crank), h)
                    due[i] = tick + k
                    x, y = step(t, h * k, x, u)
                    check_state = (tick + i) % STATE_CHECK_TICKS < k
                else:
                    if substeps == 1:
                        x, y = step(t, h * divider, x, u)
                    else:
                        hs = sched.step_of(h)
                        for ts in sched.substep_times(tick, h):
                            x, y = step(ts, hs, x, u)
                    check_state = (tick // divider + i) % STATE_CHECK_TICKS == 0
                # _finite_outputs(y) written out (a call less per device)
                if isfinite(sum(y.values())) and (not check_state or is_finite_state(x)):
                    states[i] = x
                    held[i] = y
                else:
                    self._fault(i)
            y = held[i]
            own = y[torque_name]
            own_torques.append(own)
            total = own + j_ratio * a_crank  # own torque + the rotor's inertial torque J r a_crank
            out.update(y)
            out[torque_name] = total
            crank_load += ratio * total
        out["crank_load_torque_nm"] = crank_load
        self.belt_state = self.belt.advance(
            self.belt_state, h, u["engine_speed_rpm"], u["engine_torque_nm"], tuple(own_torques)
        )
        self.tick = tick + 1
        self._last_u = u
        return out

    def rehearse(self) -> None:
        """Run the next step's device code on the current states and keep nothing.

        The models are pure, so this changes no state, counter or output; it
        only brings their code and data into the CPU caches.  The daemon calls
        it shortly before a deadline (``runtime.warmup_s``) so that the real
        step does not pay the wake-up penalty of a long sleep (on a VM the
        same step runs 2-3 times slower straight after sleeping).  It uses the
        inputs of the previous step; before the first step it does nothing.
        """
        u = self._last_u
        if u is None:
            return
        h = self.h
        tick = self.tick
        t = tick * h
        w_crank, a_crank = self.belt.crank(self.belt_state, h, u["engine_speed_rpm"])
        u = u.copy()
        for i, (device, _, _, sched, ratio, _, _, _, _) in enumerate(self._loop):
            if tick % sched.divider:
                continue
            u[SHAFT_SPEED] = ratio * w_crank
            u[SHAFT_ACCEL] = ratio * a_crank * self._accel_gain
            try:  # one (sub)step: enough to warm the code
                device.step(t, sched.step_of(h), self.states[i], u)
            except (ArithmeticError, ValueError):  # the real step meets it again and guards it
                continue

    def _step_free(self, u: dict[str, float], t: float, w_crank: float) -> dict[str, float]:
        """A step with the belt broken: each device coasts on its own inertia, ``J dw/dt = -T_load``.

        The crank carries no device load; the devices' torque outputs are their own load torques.
        """
        free = self.free_shafts
        assert free is not None
        h = self.h
        out = self._out_blank.copy()
        out["time_s"] = t
        out["engine_speed_rpm"] = w_crank * RAD_S_TO_RPM
        for i, (device, _, _, sched, _, _, _, torque_name, _) in enumerate(self._loop):
            u[SHAFT_SPEED] = free.speeds[i]
            u[SHAFT_ACCEL] = free.accels[i]
            x = self.states[i]
            y: Mapping[str, float] = self.held[i]
            for ts in sched.substep_times(self.tick, h) if self.tick % sched.divider == 0 else ():
                x, y = device.step(ts, sched.step_of(h), x, u)
            if _finite_outputs(y) and is_finite_state(x):
                self.states[i], self.held[i] = x, y
            else:
                self._fault(i)
                y = self.held[i]
            free.advance(i, h, y[torque_name], device.inertia_kg_m2)
            out.update(y)
        out["crank_load_torque_nm"] = 0.0
        zero = tuple(0.0 for _ in self._loop)
        self.belt_state = self.belt.advance(self.belt_state, h, u["engine_speed_rpm"], u["engine_torque_nm"], zero)
        self.tick += 1
        self._last_u = u
        return out

    def _fault(self, i: int) -> None:
        device = self.devices[i]
        counters = self.counters
        n = counters.device_faults.get(device.name, 0) + 1
        counters.device_faults[device.name] = n
        counters.faulted_now.add(device.name)
        if n == 1 or n % 1000 == 0:
            LOG.warning("%s: non-finite state or output at t=%.4f s, reset (%d so far)", device.name, self.time_s, n)
        self.states[i] = device.initial_state()
        self.held[i] = dict(device.idle_outputs())


def _finite_outputs(y: Mapping[str, float]) -> bool:
    # one C-level pass: a NaN or an infinity anywhere makes the sum non-finite
    # (and so does an overflow of values near 1e308, which is just as unusable)
    return math.isfinite(sum(y.values()))


def default_step(config: Config, fidelity: Fidelity) -> float:
    """The base step of a fidelity: the real-time frame for hil, ``runtime.mil_step_s`` for mil."""
    return config.runtime.frame_s if fidelity == "hil" else config.runtime.mil_step_s


#: builds one device's model from a checked configuration at a fidelity
DeviceBuilder = Callable[[Config, Fidelity], DeviceModel]

#: device name -> its builder, in belt order (registration order)
_DEVICES: dict[str, DeviceBuilder] = {}


def register_device(name: str, build: DeviceBuilder) -> None:
    """Make ``build`` part of every plant :func:`build_plant` makes.

    The plant knows no device: each device package registers itself at import
    (``auxhil.devices`` does it for the shipped ones).  Registering a name
    again replaces its builder in place.
    """
    _DEVICES[name] = build


def build_plant(config: Config, fidelity: Fidelity = "hil", step_s: float | None = None) -> Plant:
    """Every registered device at ``fidelity``, on the belt, at ``step_s``."""
    devices = [build(config, fidelity) for build in _DEVICES.values()]
    h = default_step(config, fidelity) if step_s is None else step_s
    return Plant(config, devices, h, fidelity)
