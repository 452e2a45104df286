"""Helpers for the alternator tests: parameters from default.yaml, closed-loop runs."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from auxhil.config import DEFAULT_CONFIG, read_yaml
from auxhil.devices.alternator import AlternatorModel, ElectricalParams, max_rotor_speed_rad_s, params_from_data
from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED
from auxhil.signals import RPM_TO_RAD_S

#: the plant input defaults the tests start from (config/default.yaml `inputs`)
BASE_INPUTS = {
    "electrical_load_w": 600.0,
    "alternator_setpoint_v": 14.3,
    "alternator_lrc_s": 0.0,
    "alternator_exc_limit_a": 8.0,
    "alternator_lin_age_s": 0.0,
    "alternator_lrc_cutoff_rpm": 3000.0,
    "underhood_temp_c": 25.0,
}


def default_params(**sections: Mapping[str, Any]) -> ElectricalParams:
    """The shipped parameters, with per-section overrides: ``battery={"initial_soc": 0.5}``."""
    data = read_yaml(DEFAULT_CONFIG)
    for name, values in sections.items():
        data[name] = {**data[name], **values}
    return params_from_data(data)


def model(fidelity: str = "hil", params: ElectricalParams | None = None) -> AlternatorModel:
    return AlternatorModel(params or default_params(), fidelity, max_rotor_speed_rad_s(3.0))  # type: ignore[arg-type]


def run(
    m: AlternatorModel,
    duration_s: float,
    h: float,
    rotor_rpm: Callable[[float], float] | float,
    inputs: Callable[[float], Mapping[str, float]] | Mapping[str, float] | None = None,
    every: int = 1,
    x0: Any = None,
) -> dict[str, np.ndarray]:
    """Step ``m`` for ``duration_s``; time is ``tick * h``.  Returns output arrays and ``t``."""
    n = round(duration_s / h)
    x = m.initial_state() if x0 is None else x0
    rows: dict[str, list[float]] = {name: [] for name in m.outputs}
    rows["t"] = []
    for tick in range(n):
        t = tick * h
        u = dict(BASE_INPUTS)
        if callable(inputs):
            u.update(inputs(t))
        elif inputs:
            u.update(inputs)
        rpm = rotor_rpm(t) if callable(rotor_rpm) else rotor_rpm
        u[SHAFT_SPEED] = rpm * RPM_TO_RAD_S
        u[SHAFT_ACCEL] = 0.0
        x, y = m.step(t, h, x, u)
        if tick % every == 0:
            rows["t"].append(t)
            for name, value in y.items():
                rows[name].append(value)
    out = {k: np.asarray(v) for k, v in rows.items()}
    out["_state"] = x  # type: ignore[assignment]
    return out


def replace(params: Any, **changes: Any) -> Any:
    return dataclasses.replace(params, **changes)
