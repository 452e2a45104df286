"""The device-model seam: one abstract base, concrete devices beside it.

A device model is pure and explicit in time, state and inputs, in the manner
of python-control's ``updfcn(t, x, u, params)``::

    x_next, y = model.step(t, h, x, u)

* ``t`` is the time at the start of the step (``tick * h``, never summed),
* ``h`` the step length,
* ``x`` the state the model returned last time (or :meth:`initial_state`),
  never mutated by the model,
* ``u`` a mapping of canonical plant inputs (``signals.INPUTS``) plus the
  shaft quantities the belt provides (:data:`SHAFT_SPEED`, :data:`SHAFT_ACCEL`,
  both at the device shaft, SI),
* ``y`` a mapping of the device's outputs (its :attr:`DeviceModel.outputs`).

Models never touch the bus, the clock or files.  The default integrator is
explicit Euler (thesis 3.2); a model whose dynamics need a finer step than the
frame says so with :attr:`DeviceModel.max_step_s` and the plant substeps it;
a model that may run slower than the frame says so with
:attr:`DeviceModel.rate_divider` and the plant steps it every k frames
(thesis 5.2.2).  :class:`MultiRate` does that counting and is also what a
composite model uses for its own slow parts.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Final, Literal

from auxhil.errors import ModelError
from auxhil.lazynumpy import np

Fidelity = Literal["hil", "mil"]
FIDELITIES: tuple[Fidelity, ...] = ("hil", "mil")

#: key in ``u``: the device shaft's angular speed, rad/s
SHAFT_SPEED: Final = "shaft_speed_rad_s"
#: key in ``u``: the device shaft's angular acceleration, rad/s^2
SHAFT_ACCEL: Final = "shaft_accel_rad_s2"

Inputs = Mapping[str, float]
Outputs = Mapping[str, float]
State = Any


class DeviceModel(ABC):
    """One belt-driven device (or a device's electrical system).

    Subclasses set the class attributes and implement :meth:`initial_state`
    and :meth:`step`.  Construction takes frozen, already-checked parameters.
    """

    #: section name in the parameter file and name in fault reports
    name: ClassVar[str]
    #: belt key of this device's speed ratio (``belt.<key>_speed_ratio``)
    belt_key: ClassVar[str]
    #: canonical plant inputs the model reads from ``u``
    inputs: ClassVar[tuple[str, ...]]
    #: output name -> unit; canonical names from ``signals.OUTPUTS`` or extras
    outputs: ClassVar[Mapping[str, str]]
    #: which output is the torque at the device shaft, Nm
    torque_output: ClassVar[str]

    def __init__(self, fidelity: Fidelity) -> None:
        if fidelity not in FIDELITIES:
            raise ModelError(f"expected fidelity 'hil' or 'mil', but got {fidelity!r}")
        self.fidelity: Fidelity = fidelity

    #: largest step the model tolerates, s; the plant substeps to stay under it
    max_step_s: float = math.inf
    #: largest shaft angle the model tolerates per step, rad; finite: the plant runs it every ``k`` ticks with
    #: step ``k h``, ``k`` as many ticks as that angle takes at the shaft's speed then, at least 1 and at most
    #: as many as fit in :attr:`max_step_s` (its step set by its speed, :class:`MultiRate`)
    max_step_angle_rad: float = math.inf
    #: step the model every this many plant steps (1 = every step)
    rate_divider: int = 1
    #: moment of inertia of the device rotor and pulley, kg m^2 (belt inertia term)
    inertia_kg_m2: float = 0.0

    @abstractmethod
    def initial_state(self) -> State:
        """The state at ``t = 0``; also what a faulted model is reset to."""

    @abstractmethod
    def step(self, t: float, h: float, x: State, u: Inputs) -> tuple[State, Outputs]:
        """Advance one step of length ``h`` from time ``t``; return ``(x_next, y)``."""

    def shaft_speed_rad_s(self, x: State, pulley_rad_s: float) -> float:
        """The speed its next step turns at, for :attr:`max_step_angle_rad`: the pulley's, unless a clutch
        lets the model's shaft turn at another (state ``x``), rad/s."""
        return pulley_rad_s

    def idle_outputs(self) -> Outputs:
        """Outputs published while the model is faulted or before its first step."""
        return {name: 0.0 for name in self.outputs}


@dataclass(frozen=True)
class MultiRate:
    """Which ticks a model with a slower rate runs on, and with what step.

    A model with ``divider = k`` runs on ticks ``0, k, 2k, ...`` with step
    ``k * h``; between those it holds its last outputs.  ``substeps = n``
    splits each of its steps into ``n`` equal steps.  A model with a finite
    ``angle_rad`` runs with a divider chosen at each of its runs from its
    shaft speed (:meth:`divider_at`).
    """

    #: run every this many ticks
    divider: int = 1
    #: equal substeps per run
    substeps: int = 1
    #: largest shaft angle per run, rad (``inf``: the fixed divider)
    angle_rad: float = math.inf
    #: with a finite ``angle_rad``: the largest divider (the model's ``max_step_s``)
    max_divider: int = 1

    def __post_init__(self) -> None:
        if self.divider < 1:
            raise ModelError(f"expected divider >= 1, but got {self.divider!r}")
        if self.substeps < 1:
            raise ModelError(f"expected substeps >= 1, but got {self.substeps!r}")

    def divider_at(self, speed_rad_s: float, h: float) -> int:
        """The divider of a run at shaft speed ``speed_rad_s``: as many ticks as ``angle_rad`` takes, in
        ``[1, max_divider]`` (``max_divider`` at rest); the fixed ``divider`` without an angle."""
        if not math.isfinite(self.angle_rad):
            return self.divider
        turn = abs(speed_rad_s) * h * self.max_divider
        if not turn > self.angle_rad:  # also a shaft at rest
            return self.max_divider
        return max(1, int(self.angle_rad / (abs(speed_rad_s) * h)))

    def due(self, tick: int) -> bool:
        return tick % self.divider == 0

    def step_of(self, h: float) -> float:
        """Length of one substep for a base step ``h``."""
        return h * self.divider / self.substeps

    def substep_times(self, tick: int, h: float) -> list[float]:
        """Start times of the substeps run at ``tick`` (exact, ``index * step``)."""
        hs = h * self.divider / self.substeps
        return [tick * h + i * hs for i in range(self.substeps)]

    @classmethod
    def for_model(cls, model: DeviceModel, h: float) -> MultiRate:
        """The schedule a model asks for at base step ``h``: its divider, times as many base steps as fit in its
        :attr:`~DeviceModel.max_step_s` (a model runs at its own step), then substeps to stay under that."""
        divider = max(1, int(model.rate_divider))
        if math.isfinite(model.max_step_angle_rad):
            if not (model.max_step_angle_rad > 0.0 and math.isfinite(model.max_step_s)):
                raise ModelError(f"expected a max_step_angle_rad > 0 with a finite max_step_s, but got "
                                 f"{model.max_step_angle_rad!r} and {model.max_step_s!r}")
            return cls(angle_rad=model.max_step_angle_rad, max_divider=max(1, int(model.max_step_s / h + 1e-9)))
        step = h * divider
        if math.isfinite(model.max_step_s) and model.max_step_s >= 2.0 * step:
            # each device at its own step: one that tolerates k base steps runs every k ticks (holding its
            # outputs between), e.g. the mil alternator at its 160 us on the 20 us mil grid, not 8 times as often
            divider *= int(model.max_step_s / step + 1e-9)
            step = h * divider
        substeps = 1 if not math.isfinite(model.max_step_s) else max(1, math.ceil(step / model.max_step_s - 1e-9))
        return cls(divider=divider, substeps=substeps)


def is_finite_state(x: State) -> bool:
    """True when every number in ``x`` (float, tuple, array, dataclass) is finite."""
    if isinstance(x, tuple):  # the models' NamedTuple states: their floats checked without a call each
        for v in x:
            if type(v) is float:
                if not math.isfinite(v):
                    return False
            elif not is_finite_state(v):
                return False
        return True
    if isinstance(x, float):
        return math.isfinite(x)
    if isinstance(x, (int, bool)) or x is None:  # before numpy's types: a state without arrays needs no numpy
        return True
    if isinstance(x, list):
        return all(is_finite_state(v) for v in x)
    if hasattr(x, "__dataclass_fields__"):
        return all(is_finite_state(getattr(x, k)) for k in x.__dataclass_fields__)
    if isinstance(x, np.ndarray):
        return bool(np.isfinite(x).all())
    return bool(np.isfinite(np.asarray(x, dtype=float)).all())
