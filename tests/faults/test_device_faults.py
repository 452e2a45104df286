"""Stuck actuators of the compressor and the pump: the device follows the stuck part, not the command."""

from __future__ import annotations

from collections.abc import Mapping

from numpy.testing import assert_allclose

import auxhil
from auxhil.faults import FaultSession

KEYS = ("ac_torque_nm", "ac_mass_flow_kg_s", "ac_swash_angle_deg", "pump_pressure_bar", "pump_torque_nm")


def _settled(fault: str | None, args: Mapping[str, float] | None, u: Mapping[str, float], seconds: float = 3.0,
             overrides: list[str] | None = None) -> dict[str, float]:
    plant = auxhil.build_plant(auxhil.load_config(overrides=overrides), "hil")
    session = FaultSession(plant)
    if fault:
        session.inject(fault, args, source="test")
    for _ in range(round(seconds / plant.h)):
        y = plant.step({"engine_speed_rpm": 2000.0, **u})
    return {k: y[k] for k in KEYS}


def test_clutch_stuck_engaged_drives_the_compressor_against_the_command() -> None:
    stuck = _settled("compressor.clutch_stuck_engaged", None, {"ac_clutch": 0.0, "ac_duty": 0.7})
    engaged = _settled(None, None, {"ac_clutch": 1.0, "ac_duty": 0.7})
    # the ECU opened the clutch; the stuck clutch runs the compressor exactly as an engaged one
    assert stuck["ac_torque_nm"] > 5.0 and stuck["ac_mass_flow_kg_s"] > 0.05
    assert_allclose([stuck[k] for k in KEYS], [engaged[k] for k in KEYS], rtol=1e-12)


def test_clutch_stuck_open_takes_torque_and_flow_away() -> None:
    stuck = _settled("compressor.clutch_stuck_open", None, {"ac_clutch": 1.0, "ac_duty": 0.7})
    # an open clutch: the pulley freewheels on its bearing, the compressor shaft stops, nothing is pumped
    assert stuck["ac_torque_nm"] == 0.0
    assert stuck["ac_mass_flow_kg_s"] == 0.0


def test_compressor_valve_stuck_freezes_the_stroke_against_the_command() -> None:
    at_90 = _settled("compressor.valve_stuck", {"duty": 0.4}, {"ac_clutch": 1.0, "ac_duty": 0.9})
    at_10 = _settled("compressor.valve_stuck", {"duty": 0.4}, {"ac_clutch": 1.0, "ac_duty": 0.1})
    commanded_40 = _settled(None, None, {"ac_clutch": 1.0, "ac_duty": 0.4})
    commanded_90 = _settled(None, None, {"ac_clutch": 1.0, "ac_duty": 0.9})
    # whatever the ECU commands, torque and mass flow are those of the stuck duty
    for k in ("ac_torque_nm", "ac_mass_flow_kg_s", "ac_swash_angle_deg"):
        assert_allclose(at_90[k], commanded_40[k], rtol=1e-12)
        assert_allclose(at_10[k], commanded_40[k], rtol=1e-12)
    assert commanded_90["ac_torque_nm"] > 1.5 * at_90["ac_torque_nm"]


def test_compressor_valve_stuck_also_beats_the_internal_controller() -> None:
    u = {"ac_clutch": 1.0, "ac_cooling_demand": 0.9}
    over = ["compressor.control=internal"]
    high = _settled("compressor.valve_stuck", {"duty": 0.4}, u, overrides=over)
    low = _settled("compressor.valve_stuck", {"duty": 0.4}, {**u, "ac_cooling_demand": 0.1}, overrides=over)
    external = _settled(None, None, {"ac_clutch": 1.0, "ac_duty": 0.4})
    # the controller no longer reaches the valve: the stroke is the valve characteristic's at the stuck duty
    assert_allclose(high["ac_torque_nm"], low["ac_torque_nm"], rtol=1e-12)
    assert_allclose(high["ac_mass_flow_kg_s"], external["ac_mass_flow_kg_s"], rtol=1e-12)


def test_pump_valve_stuck_holds_the_pressure_of_the_stuck_duty() -> None:
    stuck = _settled("pump.valve_stuck", {"duty": 0.8}, {"pump_valve_duty": 0.1})
    at_80 = _settled(None, None, {"pump_valve_duty": 0.8})
    at_10 = _settled(None, None, {"pump_valve_duty": 0.1})
    assert_allclose(stuck["pump_pressure_bar"], at_80["pump_pressure_bar"], rtol=1e-12)
    assert_allclose(stuck["pump_torque_nm"], at_80["pump_torque_nm"], rtol=1e-12)
    assert stuck["pump_pressure_bar"] > 1.3 * at_10["pump_pressure_bar"]


def test_clearing_a_fault_gives_the_healthy_model_back() -> None:
    plant = auxhil.build_plant(auxhil.load_config(), "hil")
    session = FaultSession(plant)
    healthy = list(plant.devices)
    fault = session.inject("pump.valve_stuck", {"duty": 0.8})
    assert plant.devices[2] is not healthy[2]
    assert [f.id for f in session.active()] == [fault.id]
    session.clear(fault.id)
    assert plant.devices == healthy
    assert session.active() == ()
    assert [e.kind for e in session.events] == ["fault", "fault_cleared"]


def test_the_valve_stuck_variant_of_an_internally_controlled_compressor_shares_its_tables() -> None:
    """Made at a frame boundary: a copy under external control, no torque table built again."""
    plant = auxhil.build_plant(auxhil.load_config(overrides=["compressor.control=internal"]), "hil")
    i = [d.name for d in plant.devices].index("compressor")
    healthy = plant.devices[i]
    FaultSession(plant).inject("compressor.valve_stuck", {"duty": 0.4}, source="test")
    inner = plant.devices[i].inner  # the stuck-inputs wrapper around the variant
    assert inner.params.control == "external" and healthy.params.control == "internal"
    assert inner._table_rows is healthy._table_rows
    assert inner._fast is not healthy._fast  # each keeps its own valve pressures
