"""The alternator's parameter sections: shipped defaults, documentation, refusals."""

from __future__ import annotations

import re

import numpy as np
import pytest

from auxhil.config import DEFAULT_CONFIG, load_config
from auxhil.devices.alternator import SECTIONS, max_rotor_speed_rad_s
from auxhil.devices.alternator.hilmap import bridge_map, hil_steady_cycle, map_key
from auxhil.devices.alternator.machine import mil_steady_cycle
from auxhil.errors import ConfigError
from auxhil.signals import RPM_TO_RAD_S

from .alt_helpers import default_params, replace


def test_shipped_defaults_are_a_14_v_150_a_12_pole_machine_at_ratio_3() -> None:
    config = load_config()
    assert config.section("alternator", SECTIONS["alternator"]).poles == 12
    assert config.belt.alternator_speed_ratio == 3.0
    p = default_params()
    assert p.regulator.setpoint_min_v == 10.6
    assert p.regulator.setpoint_max_v == 16.0
    assert p.regulator.pwm_frequency_hz == 400.0


def _section_lines(name: str) -> list[str]:
    lines = DEFAULT_CONFIG.read_text(encoding="utf-8").splitlines()
    start = lines.index(f"{name}:")
    body = []
    for line in lines[start + 1 :]:
        if line and not line.startswith(" "):
            break
        if line.strip() and not line.strip().startswith("#"):
            body.append(line)
    return body


@pytest.mark.parametrize("section", list(SECTIONS))
def test_every_parameter_line_carries_unit_and_source(section: str) -> None:
    lines = _section_lines(section)
    assert len(lines) >= 1
    for line in lines:
        assert re.search(r"#\s*[^;]+;\s*(thesis|data sheet|estimate|LIN|IEC \d|Bertotti 1998)", line), line


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("alternator.poles", 7, "alternator.poles: expected an even integer in [2, 48], but got 7"),
        ("alternator.coupling_coefficient", 1.5, "alternator.coupling_coefficient: expected a number in (0.0, 1.0]"),
        ("alternator.stator_resistance_ohm", -0.1,
         "alternator.stator_resistance_ohm: expected a number in [0.0001, 1.0], but got -0.1"),
        ("regulator.default_setpoint_v", 17.0, "regulator.default_setpoint_v: expected a voltage within"),
        ("battery.ocv_soc", [0.0, 0.5, 0.4, 0.8, 1.0], "battery.ocv_soc: expected strictly increasing values"),
        ("battery.initial_soc", 1.2, "battery.initial_soc: expected a number in [0.0, 1.0]"),
        ("loads.voltage_floor_v", "low", "loads.voltage_floor_v: expected a number, but got 'low'"),
        # physical upper ranges: a value no alternator or battery has is refused, naming the key
        ("alternator.inertia_kg_m2", 1e308,
         "alternator.inertia_kg_m2: expected a number in [0.0, 0.1], but got 1e+308"),
        ("alternator.rotor_magnetizing_inductance_h", 1e3,
         "alternator.rotor_magnetizing_inductance_h: expected a number in [0.001, 10.0], but got 1000"),
        ("alternator.dc_link_capacitance_f", 100.0,
         "alternator.dc_link_capacitance_f: expected a number in [1e-07, 10.0]"),
        ("alternator.stator_leakage_inductance_h", 1.0,
         "alternator.stator_leakage_inductance_h: expected a number in [0.0, 0.01]"),
        ("alternator.losses.core_mass_kg", -1.0, "alternator.losses.core_mass_kg: expected a number in [0.0, 20.0]"),
        ("alternator.thermal.stator_heat_capacity_j_k", 0.0,
         "alternator.thermal.stator_heat_capacity_j_k: expected a number in [10.0, 100000.0], but got 0"),
        ("alternator.field_saturation_current_a", 1e9,
         "alternator.field_saturation_current_a: expected null (linear) or a number in [0.1, 50]"),
        ("battery.capacity_ah", 1e6, "battery.capacity_ah: expected a number in [1.0, 1000.0], but got 1000000"),
        ("battery.series_resistance_ohm", 5.0, "battery.series_resistance_ohm: expected a number in [0.0001, 1.0]"),
        ("regulator.proportional_gain_per_v", 1e308,
         "regulator.proportional_gain_per_v: expected a number in [0.0, 100.0]"),
        ("inputs.underhood_temp_c", 500.0, "inputs.underhood_temp_c: expected a number in [-40.0, 150.0], but got 500"),
    ],
)
def test_bad_values_are_refused_naming_the_key(key: str, value: object, message: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_config(overrides={key: value})
    assert message in str(err.value)


def test_the_bridge_map_is_regenerated_when_parameters_change() -> None:
    """A map is cached by its grid; parameters that need another grid get a new map that fits them."""
    base = default_params().machine
    w_max = max_rotor_speed_rad_s(3.0)
    assert bridge_map(base, w_max) is bridge_map(replace(base, friction_torque_nm=0.2), w_max)
    changed = replace(base, stator_resistance_ohm=0.08, poles=16)
    assert map_key(changed, w_max) != map_key(base, w_max)
    bmap = bridge_map(changed, w_max)
    assert bmap is not bridge_map(base, w_max)
    for rpm, i_f in ((2500.0, 6.0), (6000.0, 4.0)):
        w = rpm * RPM_TO_RAD_S
        mil = mil_steady_cycle(changed, w, i_f, 14.0, 2e-5)
        hil = hil_steady_cycle(bmap, changed, w, i_f, 14.0)
        assert mil.i_dc_a > 10.0
        np.testing.assert_allclose(hil.i_dc_a, mil.i_dc_a, rtol=0.05)
        np.testing.assert_allclose(hil.torque_nm, mil.torque_nm, rtol=0.05)
