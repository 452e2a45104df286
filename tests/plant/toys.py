"""Toy device models for framework tests: physics known by hand."""

from __future__ import annotations

from typing import ClassVar

from auxhil.plant.base import SHAFT_SPEED, DeviceModel, Inputs, Outputs, State


class ViscousDevice(DeviceModel):
    """T = c * w + T0 at its shaft; counts its steps and records their times."""

    name = "toy"
    inputs: ClassVar[tuple[str, ...]] = ()
    outputs: ClassVar[dict[str, str]] = {"pump_torque_nm": "Nm", "toy_steps": "-"}
    torque_output = "pump_torque_nm"

    def __init__(self, belt_key: str = "pump", c: float = 0.01, t0: float = 1.0, inertia: float = 0.0,
                 rate_divider: int = 1, max_step_s: float = float("inf"), name: str = "toy") -> None:
        super().__init__("hil")
        self.belt_key = belt_key  # type: ignore[misc]
        self.name = name  # type: ignore[misc]
        self.c = c
        self.t0 = t0
        self.inertia_kg_m2 = inertia
        self.rate_divider = rate_divider
        self.max_step_s = max_step_s
        self.calls: list[tuple[float, float]] = []
        torque = f"{belt_key}_torque_nm" if belt_key != "compressor" else "ac_torque_nm"
        if belt_key == "alternator":
            torque = "alt_torque_nm"
        self.torque_output = torque  # type: ignore[misc]
        self.outputs = {torque: "Nm", f"{name}_steps": "-"}  # type: ignore[misc]

    def initial_state(self) -> State:
        return 0

    def step(self, t: float, h: float, x: State, u: Inputs) -> tuple[State, Outputs]:
        self.calls.append((t, h))
        w = u[SHAFT_SPEED]
        return x + 1, {self.torque_output: self.c * w + self.t0, f"{self.name}_steps": float(x + 1)}


class NanAtDevice(ViscousDevice):
    """Like ViscousDevice but its output turns NaN on the given step numbers."""

    def __init__(self, bad_steps: set[int], **kw: object) -> None:
        super().__init__(**kw)  # type: ignore[arg-type]
        self.bad_steps = bad_steps

    def step(self, t: float, h: float, x: State, u: Inputs) -> tuple[State, Outputs]:
        x2, y = super().step(t, h, x, u)
        if len(self.calls) in self.bad_steps:
            y = dict(y)
            y[self.torque_output] = float("nan")
        return x2, y


class HiddenNanDevice(ViscousDevice):
    """Like ViscousDevice, but from its ``bad_from``-th run on its state carries a NaN its outputs do not show."""

    def __init__(self, bad_from: int, **kw: object) -> None:
        super().__init__(**kw)  # type: ignore[arg-type]
        self.bad_from = bad_from

    def initial_state(self) -> State:
        return (0, 0.0)

    def step(self, t: float, h: float, x: State, u: Inputs) -> tuple[State, Outputs]:
        n, hidden = x
        _, y = super().step(t, h, n, u)
        return (n + 1, float("nan") if n + 1 >= self.bad_from else hidden), y
