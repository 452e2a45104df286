"""The mapping works against a real OEM database laid out differently (Motorola signals, FD, no cycle time)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import can
import pytest

from auxhil.bus.codec import Codec, SimStatus
from auxhil.config import Config
from auxhil.errors import ConfigError

H = 0.0016


def _ford_mapping(db: Path) -> dict[str, Any]:
    def inp(message: str, signal: str, alive: str | None = None, timeout: float | None = None) -> dict[str, Any]:
        return {"message": message, "signal": signal, "bus": "main", "factor": 1.0, "timeout_s": timeout,
                "alive": alive, "fallback": None}

    return {
        "databases": [str(db)],
        "timeout_cycles": 3.0,
        "inputs": {
            # 0x204, 10 ms, 13-bit Motorola signal, 2 rpm per bit; the 4-bit pedal counter is the alive counter
            "engine_speed_rpm": inp("EngVehicleSpThrottle", "EngAout_N_Actl", alive="ApedPosPcActl_No_Cnt"),
            # 0x43E, 100 ms: the PCM's charging-voltage command drives the alternator set point over CAN, not LIN
            "alternator_setpoint_v": inp("PowertrainData_3", "BattULoChrg_U_Cmd"),
            # 0x326 has no GenMsgCycleTime: the timeout must be given
            "ac_clutch": inp("Compressor_Req_FD1", "HvacAirCond_B_Rq", timeout=0.5),
            "steering_torque_nm": inp("EPAS_INFO", "DrvSte_Tq_Actl"),
        },
        "outputs": {
            "Engine_Clutch_Data": {"bus": "main", "alive": None, "signals": {"EngAout_N_Dsply": "engine_speed_rpm"},
                                   "factors": {}},
        },
        "status": None,
        "diagnostics": None,
        "measured": {},
    }


@pytest.fixture
def ford(shared_reference: Path, config: Config, plant_outputs: tuple[str, ...]) -> Codec:
    db = shared_reference / "oem-dbc" / "ford_lincoln_base_pt.dbc"
    return Codec.from_config(config.with_overrides({"mapping": _ford_mapping(db)}), plant_outputs)


def test_inputs_decode_from_the_oem_layout(ford: Codec) -> None:
    msg = ford.message("EngVehicleSpThrottle")
    data = msg.encode({s.name: 0 for s in msg.signals} | {"EngAout_N_Actl": 2468, "ApedPosPcActl_No_Cnt": 3},
                      scaling=True, strict=False)
    ford.feed(can.Message(arbitration_id=0x204, is_extended_id=False, is_fd=True, data=data), 0.0)
    pt3 = ford.message("PowertrainData_3")
    data = pt3.encode({s.name: 0 for s in pt3.signals} | {"BattULoChrg_U_Cmd": 14.6}, scaling=True, strict=False)
    ford.feed(can.Message(arbitration_id=pt3.frame_id, is_extended_id=False, data=data), 0.0)  # classic frame: accepted
    u = ford.inputs(0.01)
    assert u["engine_speed_rpm"] == 2468.0
    assert u["alternator_setpoint_v"] == pytest.approx(14.6, abs=0.0125)  # 0.025 V per bit
    assert u["alternator_lin_age_s"] == pytest.approx(0.01)  # the set point's message, on the main bus
    assert ford.roles == ("main",)
    assert {f["can_id"] for f in ford.receive_filters("main")} == {0x204, 0x43E, 0x326, 0x82}


def test_outputs_encode_into_the_oem_layout(ford: Codec) -> None:
    frames = ford.frames_due(0, H, {"engine_speed_rpm": 1234.0}, SimStatus())
    assert len(frames) == 1
    role, msg = frames[0]
    db = ford.message("Engine_Clutch_Data")
    assert (role, msg.arbitration_id, msg.is_fd) == ("main", db.frame_id, True)
    assert db.decode(msg.data)["EngAout_N_Dsply"] == 1234.0
    # 100 ms cycle: next due 63 ticks later (63 x 1.6 = 100.8 ms)
    assert not any(ford.frames_due(t, H, {"engine_speed_rpm": 1.0}, SimStatus()) for t in range(1, 63))
    assert ford.frames_due(63, H, {"engine_speed_rpm": 1.0}, SimStatus())


def test_missing_cycle_time_without_timeout_is_refused(shared_reference: Path, config: Config,
                                                        plant_outputs: tuple[str, ...]) -> None:
    mapping = _ford_mapping(shared_reference / "oem-dbc" / "ford_lincoln_base_pt.dbc")
    mapping["inputs"]["ac_clutch"]["timeout_s"] = None
    with pytest.raises(ConfigError, match="Compressor_Req_FD1 has no GenMsgCycleTime"):
        Codec.from_config(config.with_overrides({"mapping": mapping}), plant_outputs)
