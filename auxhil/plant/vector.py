"""``N`` plants stepped at once: the belt and vectorised device kernels, every quantity an array over the plants.

A parameter sweep runs the same scenario on many parameter points; stepped
one by one each plant costs its Python overhead (about 50 plants per core in
real time).  :class:`VectorPlant` holds ``N`` plants as arrays of shape
``(N,)`` and advances all of them with one :meth:`VectorPlant.step`, doing
what :meth:`auxhil.plant.plant.Plant.step` does for each, in the same order:

* the inputs completed with each plant's defaults, clamped to their physical
  range, a non-finite value replaced by the default (both counted per input);
* the belt in speed mode (per-plant ratios, inertias and filter; torque mode's engine model is not vectorised);
* each device's vectorised kernel at the base step (its shaft speed, and its
  shaft acceleration in ``u[SHAFT_ACCEL]``), its rotor's inertial torque
  added, the crank load summed in the devices' order;
* a plant whose device outputs or state turn non-finite gets that device
  reset to its initial state and publishes its idle outputs (counted).

A device with a vectorised kernel (``auxhil.devices.vector`` lists them: all
three hil devices) runs as arrays; the kernels stay beside their readable
scalar models and are tested equal to them.  A device without one runs as
``N`` scalar models stepped one after the other inside the same step
(:class:`LoopedDevice`), at the cost of a single plant's device each.  The
whole hil plant: about 580 plants per core in real time at ``N = 5000`` on a
loaded machine, 23x the same plants stepped one by one
(``benchmarks/vector_bench.py --alternator``, ``docs/speed.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np

from auxhil.config import Config
from auxhil.errors import ModelError
from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED, DeviceModel, MultiRate, is_finite_state
from auxhil.plant.belt import Belt
from auxhil.signals import INPUTS, OUTPUTS, RAD_S_TO_RPM, RPM_TO_RAD_S

Array = np.ndarray


class VectorDevice(Protocol):
    """What a vectorised device kernel offers (see :class:`auxhil.devices.pump.vector.VectorPumpHil`)."""

    @property
    def name(self) -> str: ...

    @property
    def belt_key(self) -> str: ...

    @property
    def outputs(self) -> Mapping[str, str]: ...

    @property
    def torque_output(self) -> str: ...

    @property
    def inertia_kg_m2(self) -> Array: ...

    def initial_state(self) -> Any: ...

    def idle_outputs(self) -> dict[str, Array]: ...

    def step(self, h: float, x: Any, u: Mapping[str, Array], shaft_speed_rad_s: Array) -> tuple[Any, dict[str, Array]]:
        """One step of every plant; ``u`` also holds ``SHAFT_ACCEL`` (the shaft acceleration, rad/s^2)."""
        ...


def finite_plants(device: VectorDevice, x: Any) -> Array:
    """Per plant: the device's state is finite.  An array state is checked as it is; any other state
    through the device's own ``finite(x)``."""
    if isinstance(x, np.ndarray):
        return np.isfinite(x)
    check = getattr(device, "finite")  # noqa: B009 - an optional member, not in the protocol
    return np.asarray(check(x), dtype=bool)


def reset_plants(device: VectorDevice, bad: Array, x: Any) -> Any:
    """The state with the plants flagged ``bad`` back at the initial state (a device with a structured
    state does it with its ``reset_where(bad, x)``)."""
    if isinstance(x, np.ndarray):
        return np.where(bad, device.initial_state(), x)
    return getattr(device, "reset_where")(bad, x)  # noqa: B009 - an optional member, as finite


class VectorPlant:
    """``N`` plants (one per configuration) with the given vectorised devices, at base step ``h``."""

    def __init__(self, configs: Sequence[Config], devices: Sequence[VectorDevice], h: float) -> None:
        if not configs:
            raise ModelError("expected at least one configuration, but got none")
        if not (h > 0 and math.isfinite(h)):
            raise ModelError(f"expected a step > 0, but got {h!r}")
        modes = sorted({c.belt.mode for c in configs})
        if modes != ["speed"]:  # torque mode has the engine model (friction, rev limiter), not vectorised
            raise ModelError(f"belt.mode: expected 'speed' for every vectorised plant, but got {modes}")
        self.n = len(configs)
        self.h = h
        self.devices = list(devices)
        belts = [
            Belt(c.belt, tuple(c.belt.ratio(d.belt_key) for d in devices),
                 tuple(float(d.inertia_kg_m2[k]) for d in devices))
            for k, c in enumerate(configs)
        ]
        self._ratios = [np.array([b.ratios[i] for b in belts]) for i in range(len(devices))]
        self._j_ratio = [np.array([b.inertias[i] * b.ratios[i] for b in belts]) for i in range(len(devices))]
        self._filter_s = np.array([c.belt.speed_filter_s for c in configs])
        #: 0 where belt.inertia_enabled is false: the devices see no shaft acceleration
        self._accel_gain = np.array([1.0 if c.belt.inertia_enabled else 0.0 for c in configs])
        defaults = [c.inputs.as_dict() for c in configs]
        self.defaults = {name: np.array([d[name] for d in defaults]) for name in defaults[0]}
        self._limits = {name: (sig.minimum, sig.maximum) for name, sig in INPUTS.items()}
        #: input name -> plant-steps it was clamped; -> plant-steps it was non-finite (default used)
        self.clamped: dict[str, int] = {}
        self.non_finite_inputs: dict[str, int] = {}
        #: device name -> plant resets after a non-finite state or output
        self.device_faults: dict[str, int] = {d.name: 0 for d in devices}
        names = ["time_s", "engine_speed_rpm", "crank_load_torque_nm"] + [n for d in devices for n in d.outputs]
        #: output names in the order of ``signals.OUTPUTS``, device extras after them (as the scalar plant's)
        self.output_names: tuple[str, ...] = tuple(
            [n for n in OUTPUTS if n in names] + [n for n in names if n not in OUTPUTS]
        )
        self._alpha_h = math.nan
        self._alpha = np.zeros(self.n)
        self.reset()

    def reset(self) -> None:
        self.tick = 0
        self.states = [d.initial_state() for d in self.devices]
        self.held = [d.idle_outputs() for d in self.devices]
        self._belt_w = np.zeros(self.n)
        self._belt_a = np.zeros(self.n)
        self._started = False

    # -- inputs --

    def complete_inputs(self, given: Mapping[str, float | Array]) -> dict[str, Array]:
        """Each plant's defaults overlaid with ``given`` (scalars or arrays of ``N``), clamped and finite."""
        u = dict(self.defaults)
        for name, value in given.items():
            lim = self._limits.get(name)
            if lim is None:
                raise KeyError(f"expected a plant input name, but got {name!r}")
            v = np.broadcast_to(np.asarray(value, dtype=float), (self.n,))
            lo, hi = lim
            inside = (v >= lo) & (v <= hi)
            if inside.all():
                u[name] = v
                continue
            bad = np.isnan(v) | (np.isinf(v) & ~((v > 0) & math.isinf(hi)))
            n_bad = int(bad.sum())
            if n_bad:
                self.non_finite_inputs[name] = self.non_finite_inputs.get(name, 0) + n_bad
            clamp = ~inside & ~bad
            n_clamp = int(clamp.sum())
            if n_clamp:
                self.clamped[name] = self.clamped.get(name, 0) + n_clamp
            u[name] = np.where(bad, self.defaults[name], np.where(v < lo, lo, np.where(v > hi, hi, v)))
        return u

    # -- stepping --

    def _crank(self, rpm: Array) -> tuple[Array, Array]:
        h = self.h
        if self._alpha_h != h:
            self._alpha_h = h
            self._alpha = 1.0 - np.exp(-h / self._filter_s)
        w_in = rpm * RPM_TO_RAD_S
        return w_in, self._alpha * (w_in - self._belt_w) / h

    def _advance(self, rpm: Array) -> None:
        h = self.h
        w_in = rpm * RPM_TO_RAD_S
        w_f = self._belt_w + self._alpha * (w_in - self._belt_w)
        self._belt_a = (w_f - self._belt_w) / h
        self._belt_w = w_f

    def step(self, given: Mapping[str, float | Array]) -> dict[str, Array]:
        """One base step of every plant from ``t = tick * h``; outputs are arrays of ``N`` (``time_s`` too)."""
        u = self.complete_inputs(given)
        h = self.h
        t = self.tick * h
        rpm = u["engine_speed_rpm"]
        if not self._started:
            self._belt_w = rpm * RPM_TO_RAD_S
            self._belt_a = np.zeros(self.n)
            self._started = True
        w_crank, a_crank = self._crank(rpm)
        out: dict[str, Array] = {"time_s": np.full(self.n, t), "engine_speed_rpm": w_crank * RAD_S_TO_RPM}
        own_torques: list[Array] = []
        crank_load: Array | float = 0.0
        for i, device in enumerate(self.devices):
            ratio = self._ratios[i]
            u[SHAFT_ACCEL] = ratio * a_crank * self._accel_gain
            with np.errstate(invalid="ignore", over="ignore"):  # a non-finite plant is caught by the guard
                x, y = device.step(h, self.states[i], u, ratio * w_crank)
            self.states[i], self.held[i] = self._guard(device, x, y, i)
            y = self.held[i]
            own = y[device.torque_output]
            own_torques.append(own)
            total = own + self._j_ratio[i] * a_crank
            out.update(y)
            out[device.torque_output] = total
            crank_load = crank_load + ratio * total
        out["crank_load_torque_nm"] = np.broadcast_to(crank_load, (self.n,))
        self._advance(rpm)
        self.tick += 1
        return out

    def _guard(self, device: VectorDevice, x: Any, y: dict[str, Array], i: int) -> tuple[Any, dict[str, Array]]:
        """Plants whose outputs or state are not finite: the device reset, its idle outputs published."""
        # one stack and one reduction rather than an add per output (a device gives (N,) arrays)
        total = np.stack(list(y.values())).sum(axis=0)
        ok = np.isfinite(total) & finite_plants(device, x)
        if ok.all():
            return x, y
        bad = ~ok
        self.device_faults[device.name] += int(bad.sum())
        x = reset_plants(device, bad, x)
        idle = device.idle_outputs()
        return x, {name: np.where(bad, idle[name], v) for name, v in y.items()}


class LoopedState(NamedTuple):
    """The state of :class:`LoopedDevice`: its tick count, each plant's scalar state and held outputs."""

    tick: int
    states: tuple[Any, ...]
    held: tuple[Mapping[str, float], ...]


class LoopedDevice:
    """``N`` scalar device models behind the :class:`VectorDevice` seam, stepped one by one.

    For a device without a vectorised kernel: a :class:`VectorPlant` steps its
    array devices as arrays and this one plant after plant, each model with
    the scalar :class:`~auxhil.plant.plant.Plant`'s inputs, schedule
    (:class:`~auxhil.plant.base.MultiRate`, outputs held between runs) and
    time ``tick * h``, so the results are those of ``N`` single plants.  It
    costs what ``N`` such device steps cost in Python.
    """

    def __init__(self, models: Sequence[DeviceModel], h: float) -> None:
        if not models:
            raise ModelError("expected at least one device model, but got none")
        first = models[0]
        self.models = list(models)
        self.n = len(models)
        self.name = first.name
        self.belt_key = first.belt_key
        self.outputs = first.outputs
        self.torque_output = first.torque_output
        self.inertia_kg_m2 = np.array([m.inertia_kg_m2 for m in models], dtype=float)
        self._inputs = tuple(first.inputs)
        self._schedules = [MultiRate.for_model(m, h) for m in models]

    def initial_state(self) -> LoopedState:
        return LoopedState(0, tuple(m.initial_state() for m in self.models),
                           tuple(dict(m.idle_outputs()) for m in self.models))

    def idle_outputs(self) -> dict[str, Array]:
        idle = [m.idle_outputs() for m in self.models]
        return {name: np.array([y[name] for y in idle], dtype=float) for name in self.outputs}

    def finite(self, x: LoopedState) -> Array:
        return np.array([is_finite_state(s) for s in x.states])

    def reset_where(self, bad: Array, x: LoopedState) -> LoopedState:
        states = tuple(m.initial_state() if b else s for m, b, s in zip(self.models, bad, x.states))
        held = tuple(dict(m.idle_outputs()) if b else y for m, b, y in zip(self.models, bad, x.held))
        return LoopedState(x.tick, states, held)

    def step(self, h: float, x: LoopedState, u: Mapping[str, Array], shaft_speed_rad_s: Array
             ) -> tuple[LoopedState, dict[str, Array]]:
        tick = x.tick
        columns = {name: u[name].tolist() for name in self._inputs}
        speeds = shaft_speed_rad_s.tolist()
        accels = u[SHAFT_ACCEL].tolist()
        states = list(x.states)
        held = list(x.held)
        for k, (model, sched) in enumerate(zip(self.models, self._schedules)):
            if tick % sched.divider:
                continue
            uk = {name: values[k] for name, values in columns.items()}
            uk[SHAFT_SPEED] = speeds[k]
            uk[SHAFT_ACCEL] = accels[k]
            xk = states[k]
            hs = sched.step_of(h)
            for ts in sched.substep_times(tick, h):
                xk, yk = model.step(ts, hs, xk, uk)
            states[k], held[k] = xk, yk
        y = {name: np.array([yk[name] for yk in held], dtype=float) for name in self.outputs}
        return LoopedState(tick + 1, tuple(states), tuple(held)), y
