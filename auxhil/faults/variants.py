"""How each plant fault changes its device: a faulted variant of the healthy model.

A variant takes the healthy model's state unchanged, so the plant swaps it in
at a frame boundary and swaps the healthy model back when the last fault on
that device clears.  Variants are built off the frame, from the set of
faults active on a device:

* ``alternator.*`` and ``regulator.stuck_full_field``: the circuit changes
  (:mod:`auxhil.devices.alternator.faulted`);
* a stuck actuator or a lost wire: the device's own input is held at the
  stuck value whatever the ECU commands (:class:`StuckInputs`), and a
  compressor under internal control is switched to its valve's duty
  characteristic (the controller no longer reaches the valve);
* ``belt.*``: the belt itself (:meth:`auxhil.plant.plant.Plant.set_belt_fault`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

from auxhil.devices.alternator.faulted import AlternatorFault, faulted_variant
from auxhil.devices.alternator.model import AlternatorModel
from auxhil.devices.compressor.model import Compressor
from auxhil.plant.base import DeviceModel, Inputs, Outputs, State

#: fault target -> the device (``DeviceModel.name``) it changes
DEVICE_OF_TARGET = {"alternator": "alternator", "regulator": "alternator", "compressor": "compressor",
                    "pump": "pump"}

#: (fault name, args, time it was applied in s) of the faults active on one device
Active = Sequence[tuple[str, Mapping[str, Any], float]]


class StuckInputs(DeviceModel):
    """A device whose actuators are stuck: some of its inputs are held whatever the ECU commands.

    The held values are written into the step's input mapping for the wrapped
    model's step and the commanded ones put back afterwards (no allocation
    per step).  An input in ``aging`` is an age that keeps growing from the
    fault's time ``t0`` (a lost wire: the last frame ever seen came then).
    Everything else is the wrapped model's.
    """

    name: ClassVar[str] = ""
    belt_key: ClassVar[str] = ""
    inputs: ClassVar[tuple[str, ...]] = ()
    outputs: ClassVar[Mapping[str, str]] = {}
    torque_output: ClassVar[str] = ""

    def __init__(self, inner: DeviceModel, held: Mapping[str, float], aging: Mapping[str, float]) -> None:
        super().__init__(inner.fidelity)
        self.inner = inner
        #: (input name, held value or t0, is an age)
        self.held = tuple((n, v, False) for n, v in held.items()) + tuple((n, t0, True) for n, t0 in aging.items())
        self._saved = [0.0 for _ in self.held]
        self.max_step_s = inner.max_step_s
        self.max_step_angle_rad = inner.max_step_angle_rad
        self.rate_divider = inner.rate_divider
        self.inertia_kg_m2 = inner.inertia_kg_m2

    def initial_state(self) -> State:
        return self.inner.initial_state()

    def idle_outputs(self) -> Outputs:
        return self.inner.idle_outputs()

    def shaft_speed_rad_s(self, x: State, pulley_rad_s: float) -> float:
        return self.inner.shaft_speed_rad_s(x, pulley_rad_s)

    def step(self, t: float, h: float, x: State, u: Inputs) -> tuple[State, Outputs]:
        mutable: dict[str, float] = u  # type: ignore[assignment]  # the plant's own per-step dict
        saved = self._saved
        for k, (name, value, is_age) in enumerate(self.held):
            commanded = mutable[name]
            saved[k] = commanded
            if is_age:
                value = t - value if t - value > commanded else commanded
            mutable[name] = value
        try:
            return self.inner.step(t, h, x, u)
        finally:
            for k, (name, _, _) in enumerate(self.held):
                mutable[name] = saved[k]


_STUCK_CLASSES: dict[type, type[StuckInputs]] = {}


def stuck(inner: DeviceModel, held: Mapping[str, float], aging: Mapping[str, float] | None = None) -> DeviceModel:
    """``inner`` with ``held`` inputs stuck and ``aging`` ones growing from their t0 (``inner`` when none)."""
    if not held and not aging:
        return inner
    cls = type(inner)
    wrapper = _STUCK_CLASSES.get(cls)
    if wrapper is None:  # one subclass per device class, carrying its class-level declarations
        wrapper = type(f"Stuck{cls.__name__}", (StuckInputs,), {
            "name": inner.name, "belt_key": inner.belt_key, "inputs": inner.inputs,
            "outputs": inner.outputs, "torque_output": inner.torque_output,
        })
        _STUCK_CLASSES[cls] = wrapper
    return wrapper(inner, held, aging or {})


def _alternator(base: DeviceModel, active: Active) -> DeviceModel:
    assert isinstance(base, AlternatorModel)
    fault = AlternatorFault()
    aging: dict[str, float] = {}
    for name, args, applied_s in active:
        if name == "alternator.battery_disconnect":
            fault = dataclasses.replace(fault, battery_connected=False)
        elif name == "alternator.diode_open":
            fault = dataclasses.replace(fault, open_diodes=fault.open_diodes | {int(args["diode"])})
        elif name == "alternator.diode_short":
            fault = dataclasses.replace(fault, shorted_diode=int(args["diode"]))
        elif name == "alternator.phase_open":
            k = int(args["phase"])
            fault = dataclasses.replace(fault, open_diodes=fault.open_diodes | {k, k + 3})
        elif name == "alternator.field_open":
            fault = dataclasses.replace(fault, field_open=True)
        elif name == "regulator.stuck_full_field":
            fault = dataclasses.replace(fault, full_field=True)
        elif name == "regulator.lin_lost":
            aging["alternator_lin_age_s"] = applied_s
        else:
            raise NotImplementedError(name)
    return stuck(faulted_variant(base, fault), {}, aging)


def _compressor(base: DeviceModel, active: Active) -> DeviceModel:
    assert isinstance(base, Compressor)
    held: dict[str, float] = {}
    model: DeviceModel = base
    for name, args, _ in active:
        if name == "compressor.clutch_stuck_engaged":
            held["ac_clutch"] = 1.0
        elif name == "compressor.clutch_stuck_open":
            held["ac_clutch"] = 0.0
        elif name == "compressor.valve_stuck":
            held["ac_duty"] = float(args["duty"])
            if base.params.control != "external":
                model = base.with_control("external")
        else:
            raise NotImplementedError(name)
    return stuck(model, held)


def _pump(base: DeviceModel, active: Active) -> DeviceModel:
    held: dict[str, float] = {}
    for name, args, _ in active:
        if name == "pump.valve_stuck":
            held["pump_valve_duty"] = float(args["duty"])
        else:
            raise NotImplementedError(name)
    return stuck(base, held)


_BUILDERS = {"alternator": _alternator, "compressor": _compressor, "pump": _pump}


def device_variant(base: DeviceModel, active: Active) -> DeviceModel:
    """The model of device ``base.name`` with every fault in ``active`` (``base`` when there are none)."""
    if not active:
        return base
    return _BUILDERS[base.name](base, active)


#: plant faults whose physics is not modelled yet (refused by name when injected)
NOT_MODELLED: frozenset[str] = frozenset()
