"""Helpers shared by the pump tests: parameters and constant-speed runs."""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import numpy as np

from auxhil.config import load_config
from auxhil.devices.pump import PumpMil, PumpParams
from auxhil.plant.base import SHAFT_SPEED

DEFAULT = load_config().section("pump", PumpParams)


def params(**changes: Any) -> PumpParams:
    """The default pump parameters with ``changes`` (checked like a file)."""
    return dataclasses.replace(DEFAULT, **changes)


def zero_lap(vanes: int) -> dict[str, Any]:
    """Port angles for ``vanes`` whose lands are exactly one pitch, centred on the volume extrema."""
    pitch = 360.0 / vanes
    return {
        "vanes": vanes,
        "inlet_open_deg": pitch / 2,
        "inlet_close_deg": 90.0 - pitch / 2,
        "outlet_open_deg": 90.0 + pitch / 2,
        "outlet_close_deg": 180.0 - pitch / 2,
    }


def fixed_pressure(pressure_bar: float, **changes: Any) -> PumpParams:
    """Parameters whose circuit holds ``pressure_bar`` at any speed >= 100 rad/s.

    No boost, bypass closed by the duty-1 input, flow limit well below the
    pump's flow at 100 rad/s: the gear then passes the regulated flow at
    exactly the standby pressure.
    """
    base: dict[str, Any] = {
        "standby_pressure_bar": pressure_bar,
        "boost_pressure_bar": tuple(0.0 for _ in DEFAULT.boost_torque_nm),
        "relief_pressure_bar": max(2.0 * pressure_bar, 10.0),
        "flow_limit_l_min": 4.0,
    }
    base.update(changes)
    return params(**base)


@dataclasses.dataclass
class Run:
    """Samples of one constant-speed mil run after the warm-up."""

    params: PumpParams
    speed_rad_s: float
    angle_step_rad: float
    torque_nm: np.ndarray
    friction_nm: np.ndarray
    seal_min_pa: float
    seal_max_pa: float


def run_mil(p: PumpParams, w: float, revs: int = 2, warmup_revs: int = 1, angle_step_deg: float = 0.5) -> Run:
    """Step the mil pump at constant shaft speed ``w`` (rad/s), duty 1, no steering."""
    model = PumpMil(p, 1.0)
    h = math.radians(angle_step_deg) / w
    per_rev = round(360.0 / angle_step_deg)
    x = model.initial_state()
    u = {SHAFT_SPEED: w, "pump_valve_duty": 1.0, "steering_torque_nm": 0.0}
    torque, friction = [], []
    lo, hi = math.inf, -math.inf
    for k in range((warmup_revs + revs) * per_rev):
        x, y = model.step(k * h, h, x, u)
        if k >= warmup_revs * per_rev:
            torque.append(y["pump_torque_nm"])
            friction.append(y["pump_friction_torque_nm"])
            lo = min(lo, float(x.seal_pressure_pa.min()))
            hi = max(hi, float(x.seal_pressure_pa.max()))
    return Run(p, w, math.radians(angle_step_deg), np.array(torque), np.array(friction), lo, hi)


@functools.lru_cache(maxsize=64)
def cached_fixed_pressure_run(pressure_bar: float, w: float, model: str, vanes: int = 10) -> Run:
    """A cached :func:`run_mil` of :func:`fixed_pressure` with friction off and eta = 1."""
    p = fixed_pressure(
        pressure_bar, friction_coefficient=0.0, efficiency=1.0, pressure_model=model, **zero_lap(vanes)
    )
    return run_mil(p, w)
