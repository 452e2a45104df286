"""Faults in an offline replay: the plant changes at its tick as in ``simulate``, bus faults act on the frames
``--out`` writes, every fault is an event in ``events.jsonl``, and a bad schedule is refused before any work."""

from __future__ import annotations

import json
import math
from pathlib import Path

import can
import numpy as np
import pytest
from numpy.testing import assert_allclose

from auxhil import simulate
from auxhil.bus.codec import Codec
from auxhil.cli import main
from auxhil.devices.alternator import MachineParams
from auxhil.errors import ConfigError
from auxhil.plant.plant import build_plant
from auxhil.replay import replay_log
from auxhil.replayfaults import FaultRun, fault_schedule, load_schedule, parse_inline
from auxhil.scenario import Scenario, scenario_from_data
from auxhil.signals import RPM_TO_RAD_S

from .replay_support import write_ecu_log

#: a steady drive: the alternator charging, the compressor engaged, the pump at half duty
DRIVE = {
    "duration_s": 1.0,
    "inputs": {"engine_speed_rpm": 2000.0, "electrical_load_w": 800.0, "ac_clutch": 1, "ac_duty": 0.6,
               "pump_valve_duty": 0.5},
}
OUTPUTS = ("ac_torque_nm", "alt_torque_nm", "pump_torque_nm", "crank_load_torque_nm", "alt_current_a",
           "alt_exc_current_a", "battery_voltage_v", "pump_pressure_bar", "ac_shaft_speed_rpm")


def _drive(faults: list[dict[str, object]] | None = None) -> Scenario:
    return scenario_from_data({**DRIVE, **({"faults": faults} if faults else {})})


@pytest.fixture(scope="module")
def drive_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The emulated ECU's frames for :data:`DRIVE` (on the frame grid: replay sees what simulate sees)."""
    return write_ecu_log(tmp_path_factory.mktemp("drive") / "drive.asc", _drive())


def _both(log: Path, fault: dict[str, object]) -> tuple[simulate.SimResult, object]:
    sc = _drive([fault])
    sim = simulate.run(sc)
    rep = replay_log(log, sc.config, keep=True, faults=sc.faults)
    return sim, rep


def test_belt_break_in_replay_is_the_same_coast_down_as_in_simulate(drive_log: Path) -> None:
    sim, rep = _both(drive_log, {"fault": "belt.break", "at_s": 0.5})
    n = rep.steps  # type: ignore[attr-defined]
    for name in OUTPUTS:  # the same plant change at the same tick: the same trajectories (see the round trip)
        assert_allclose(rep.column(name), sim.column(name)[:n], rtol=1e-9, atol=1e-9, err_msg=name)  # type: ignore[attr-defined]
    k = math.ceil(0.5 / sim.step_s)
    assert [(e.kind, e.fault, e.tick) for e in rep.events] == [("fault", "belt.break", k)]  # type: ignore[attr-defined]
    crank = rep.column("crank_load_torque_nm")  # type: ignore[attr-defined]
    assert crank[k - 1] > 5.0 and np.all(crank[k:] == 0.0)  # the crank no longer carries the devices
    # the compressor's shaft coasts on its own load: J dw/dt = -T_load (explicit Euler on the frame)
    plant = build_plant(_drive().config)
    j = next(d for d in plant.devices if d.name == "compressor").inertia_kg_m2
    w = rep.column("ac_shaft_speed_rpm")[k:k + 60] * RPM_TO_RAD_S  # type: ignore[attr-defined]
    torque = rep.column("ac_torque_nm")[k:k + 60]  # type: ignore[attr-defined]
    assert w[0] > 100.0 and w[-1] < 0.9 * w[0]
    assert_allclose(np.diff(w) / sim.step_s, -torque[:-1] / j, rtol=1e-9)  # w_(n+1) = w_n - h T_n / J


def test_field_open_in_replay_decays_with_the_field_time_constant(drive_log: Path) -> None:
    sim, rep = _both(drive_log, {"fault": "alternator.field_open", "at_s": 0.4})
    mp = _drive().config.section("alternator", MachineParams)
    k = math.ceil(0.4 / sim.step_s)
    r_f = mp.rotor_resistance_at(rep.column("alt_rotor_temp_c")[k])  # type: ignore[attr-defined]  # the winding at its temperature
    i = rep.column("alt_exc_current_a")[k:] + mp.freewheel_diode_drop_v / r_f  # type: ignore[attr-defined]
    h = sim.step_s
    slope = np.polyfit(np.arange(10, 120) * h, np.log(i[10:120]), 1)[0]
    assert_allclose(-1.0 / slope, mp.rotor_inductance_h / r_f, rtol=0.01)
    n = rep.steps  # type: ignore[attr-defined]
    assert_allclose(rep.column("alt_exc_current_a"), sim.column("alt_exc_current_a")[:n], rtol=1e-9, atol=1e-9)  # type: ignore[attr-defined]


def _sent(path: Path, frame_id: int) -> list[can.Message]:
    with can.LogReader(str(path)) as reader:
        return [m for m in reader if m.arbitration_id == frame_id and not m.is_rx and not m.is_error_frame]


def test_bus_faults_act_on_the_frames_replay_writes(drive_log: Path, tmp_path: Path) -> None:
    sc = _drive()
    schedule = fault_schedule(None, [
        "bus.stop@0.3,until_s=0.6,message=SIM_Electrical",
        "bus.cycle@0.3,message=SIM_Pump,cycle_s=0.1",
        "bus.freeze_counter@0.3,until_s=0.7,message=SIM_Alternator",
    ])
    result = replay_log(drive_log, sc.config, out=tmp_path / "o.asc", csv_dir=tmp_path / "csv", faults=schedule)
    replay_log(drive_log, sc.config, out=tmp_path / "h.asc")
    t0 = result.t0
    codec = Codec.from_config(sc.config, build_plant(sc.config).output_names)

    def times(path: Path, name: str) -> np.ndarray:
        return np.array([m.timestamp - t0 for m in _sent(path, codec.message(name).frame_id)])

    # bus.stop: SIM_Electrical missing from 0.3 s to 0.6 s, on its 10 ms cycle outside the window
    t = times(tmp_path / "o.asc", "SIM_Electrical")
    assert not np.any((t > 0.3 - 1e-6) & (t < 0.6 - 1e-6))
    assert np.any(t < 0.3) and np.any(t > 0.6)
    assert_allclose(np.diff(t[t > 0.6]), 0.010, atol=0.0017)  # back on its own period (one frame of grid)
    # bus.cycle: SIM_Pump at 100 ms from 0.3 s on, 20 ms before
    t = times(tmp_path / "o.asc", "SIM_Pump")
    assert_allclose(np.diff(t[t < 0.3]), 0.020, atol=0.0017)
    assert_allclose(np.diff(t[t > 0.3 - 1e-6]), 0.100, atol=0.0017)
    # bus.freeze_counter: Alternator_Alive repeats from 0.3 s to 0.7 s, counts before and after
    msg = codec.message("SIM_Alternator")
    frames = _sent(tmp_path / "o.asc", msg.frame_id)
    alive = np.array([msg.decode(m.data)["Alternator_Alive"] for m in frames])
    t = np.array([m.timestamp - t0 for m in frames])
    frozen = alive[(t > 0.3 + 0.021) & (t < 0.7 - 1e-6)]
    assert len(frozen) > 10 and np.all(frozen == frozen[0])
    modulo = 1 << msg.get_signal_by_name("Alternator_Alive").length
    for counting in (alive[t < 0.3 - 1e-6], alive[t > 0.7 + 1e-6]):
        assert len(counting) > 5 and np.all(np.diff(counting) % modulo == 1)
    # everything else is what a healthy replay sends
    for name in ("SIM_Engine", "SIM_Torques", "SIM_Compressor"):
        assert_allclose(times(tmp_path / "o.asc", name), times(tmp_path / "h.asc", name))
    events = [json.loads(line) for line in (tmp_path / "csv" / "events.jsonl").read_text().splitlines()]
    assert [(e["event"], e["fault"]) for e in events] == [
        ("fault", "bus.stop"), ("fault", "bus.cycle"), ("fault", "bus.freeze_counter"),
        ("fault_cleared", "bus.stop"), ("fault_cleared", "bus.freeze_counter")]
    h = sc.config.runtime.frame_s
    assert [e["tick"] for e in events] == [math.ceil(s / h - 1e-9) for s in (0.3, 0.3, 0.3, 0.6, 0.7)]
    assert all(e["source"] == "scenario" and e["time_s"] == pytest.approx(e["tick"] * h) for e in events)
    assert events[1]["args"] == {"message": "SIM_Pump", "cycle_s": 0.1}


def test_a_replay_without_faults_writes_an_empty_events_file(drive_log: Path, tmp_path: Path) -> None:
    result = replay_log(drive_log, _drive().config, csv_dir=tmp_path)
    assert result.events == () and (tmp_path / "events.jsonl").read_text() == ""


def test_the_cli_plays_a_scenario_file_and_inline_faults(drive_log: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    scen = tmp_path / "s.yaml"
    scen.write_text("duration_s: 1\nfaults:\n  - {fault: alternator.diode_open, at_s: 0.2, until_s: 0.3, "
                    "args: {diode: 2}}\n")
    out = tmp_path / "out"
    assert main(["replay", str(drive_log), "--faults", str(scen), "--fault", "belt.slip@0.5,device=2,fraction=0.3",
                 "--csv", str(out)]) == 0
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert [(e["event"], e["fault"], e["args"]) for e in events] == [
        ("fault", "alternator.diode_open", {"diode": 2}), ("fault_cleared", "alternator.diode_open", {"diode": 2}),
        ("fault", "belt.slip", {"device": 2, "fraction": 0.3})]
    assert "fault belt.slip (f2) at tick 313" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "message"), [
    (["--fault", "alternator.diod_open@1"],
     "--fault 'alternator.diod_open@1': fault: expected a fault name from `auxhil faults`, but got "
     "'alternator.diod_open' (did you mean alternator.diode_open"),
    (["--fault", "alternator.diode_open@1,diod=2"], "args.diod: expected one of diode for alternator.diode_open, "
     "but got an unknown argument (did you mean diode?)"),
    (["--fault", "belt.break"], "--fault 'belt.break': expected NAME@AT_S"),
    (["--fault", "belt.break@-1"], "at_s: expected a time >= 0 s, but got -1"),
    (["--fault", "bus.stop@0.1", "--csv", "X"],
     "faults[0].fault: expected a plant fault (replay writes the simulator's frames only with --out), "
     "but got 'bus.stop'"),
    (["--fault", "bus.hold@0.1,signal=Nope", "--out", "X.asc"], "args.signal: expected a signal of SIM_Electrical"),
    (["--fault", "belt.break@0.1", "--realtime"], "--faults/--fault: expected an offline replay, but got --realtime"),
])
def test_bad_faults_are_refused_in_one_line_before_any_work(drive_log: Path, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str],
                                                            argv: list[str], message: str) -> None:
    argv = [a.replace("X", str(tmp_path / "o")) for a in argv]
    assert main(["replay", str(drive_log), *argv]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert message in err
    assert not any(tmp_path.iterdir())  # nothing written


def test_a_schedule_file_is_refused_with_its_path_and_key(tmp_path: Path) -> None:
    bad = tmp_path / "f.yaml"
    bad.write_text("- {fault: alternator.diode_open, at_s: 1.0, args: {diode: 9}}\n")
    with pytest.raises(ConfigError) as err:
        load_schedule(bad)
    assert str(err.value) == f"{bad}: faults[0].args.diode: expected an integer in [0, 5] -, but got 9"
    bad.write_text("inputs: {}\n")
    with pytest.raises(ConfigError, match="but got a mapping without faults"):
        load_schedule(bad)
    good = tmp_path / "g.yaml"
    good.write_text("faults: [{fault: belt.break, at_s: 2}, {fault: belt.slip, at_s: 1}]\n")
    assert [e.fault for e in fault_schedule(good, ["pump.valve_stuck@1.5,duty=0.2"])] == [
        "belt.slip", "pump.valve_stuck", "belt.break"]
    assert parse_inline("pump.valve_stuck@1.5,until_s=2,duty=0.2").as_json() == {
        "fault": "pump.valve_stuck", "at_s": 1.5, "until_s": 2.0, "args": {"duty": 0.2}}


def test_the_codec_of_the_replay_is_where_bus_faults_are_checked() -> None:
    """A bus fault naming a message the simulator does not send is refused by the send side (TxFaults)."""
    sc = _drive()
    plant = build_plant(sc.config)
    codec = Codec.from_config(sc.config, plant.output_names)
    with pytest.raises(ConfigError, match="expected one of the sent messages"):
        FaultRun(plant, codec, fault_schedule(None, ["bus.stop@0,message=ECU_Nope"]), frames=True)
