"""The shipped LDF read into specs; the frame codec against ldfparser, the DBC form and hand-worked bytes."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import cantools
import ldfparser
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auxhil.errors import CodecError, ConfigError
from auxhil.lin.ldf import read_ldf
from auxhil.lin.spec import LinFrameSpec, LinSignalSpec, ProductId, SignalRef, SlotKind

ROOT = Path(__file__).resolve().parents[2]
LDF_PATH = ROOT / "dbc" / "auxhil_regulator.ldf"
DBC_PATH = ROOT / "dbc" / "auxhil_lin.dbc"

SPEC = read_ldf(LDF_PATH)
REFERENCE = ldfparser.parse_ldf(str(LDF_PATH), pad_with_zero=False)


def test_the_shipped_ldf_describes_the_regulator() -> None:
    assert SPEC.protocol_version == "2.1"
    assert SPEC.baudrate == 19200
    assert (SPEC.master.name, SPEC.master.timebase_s) == ("ECU", 0.01)
    control, status = SPEC.frame("AltControl"), SPEC.frame("AltStatus")
    assert (control.frame_id, control.length, control.publisher) == (0x29, 5, "ECU")
    assert (status.frame_id, status.length, status.publisher) == (0x11, 4, "REG")
    assert control.signal_names == (
        "AltTargetVoltage", "AltLrcRamp", "AltLrcCutoffSpeed", "AltExcLimit", "AltControl_Alive",
    )
    reg = SPEC.slave("REG")
    assert reg.configured_nad == 0x10
    assert reg.product_id == ProductId(supplier_id=0x4158, function_id=0x0A17, variant=0x01)
    assert reg.response_error == "AltStatRespError"
    assert SPEC.published_by("REG") == (status,)
    normal = SPEC.schedule_table("Normal")
    assert [(s.kind, s.name, s.frame_id, s.delay_s) for s in normal.slots] == [
        (SlotKind.FRAME, "AltControl", 0x29, 0.01), (SlotKind.FRAME, "AltStatus", 0x11, 0.01),
    ]
    diag = SPEC.schedule_table("Diagnostic")
    assert [s.kind for s in diag.slots][2:] == [SlotKind.MASTER_REQUEST, SlotKind.SLAVE_RESPONSE]
    assert [s.frame_id for s in diag.slots][2:] == [0x3C, 0x3D]


def test_the_specs_agree_with_ldfparsers_object_model() -> None:
    for ref in REFERENCE.get_unconditional_frames():
        frame = SPEC.frame(ref.name)
        assert (frame.frame_id, frame.length, frame.publisher) == (ref.frame_id, ref.length, ref.publisher.name)
        assert [(s.start_bit, s.name, s.width, s.init_value) for s in frame.signals] == [
            (offset, s.name, s.width, s.init_value) for offset, s in ref.signal_map
        ]


def test_hand_worked_control_frame() -> None:
    # 14.0 V: (14.0 - 10.6) / 0.025 = 136 = 0x88; 3.0 s / 0.1 = 30 = 0x1E; 3000 rpm / 25 = 120 = 0x78;
    # 10 A / 0.1 = 100 = 0x64; alive 5 in bits 32-35, bits 36-39 unused and recessive -> 0xF5
    data = SPEC.frame("AltControl").encode(
        {"AltTargetVoltage": 14.0, "AltLrcRamp": 3.0, "AltLrcCutoffSpeed": 3000, "AltExcLimit": 10.0,
         "AltControl_Alive": 5}
    )
    assert data == bytes([0x88, 0x1E, 0x78, 0x64, 0xF5])


def test_hand_worked_status_frame() -> None:
    # duty 0.5 / 0.004 = 125 = 0x7D; flags electrical (bit 8) and excitation limit (bit 11) -> 0x9, alive 3 in
    # bits 12-15 -> byte 1 = 0x39; 4.56 A / 0.01 = 456 = 0x1C8 in bits 16-27 -> byte 2 = 0xC8, byte 3 low nibble 1;
    # response_error 0 in bit 28, bits 29-31 recessive -> byte 3 = 0xE1
    frame = SPEC.frame("AltStatus")
    data = frame.encode(
        {"AltDutyLin": 0.5, "AltStatFlagElectrical": "fault", "AltStatFlagExcLimit": "fault", "AltStatus_Alive": 3,
         "AltExcCurrentLin": 4.56}
    )
    assert data == bytes([0x7D, 0x39, 0xC8, 0xE1])
    decoded = frame.decode(data)
    assert decoded["AltStatFlagElectrical"] == "fault" and decoded["AltStatFlagMechanical"] == "ok"
    assert decoded["AltExcCurrentLin"] == pytest.approx(4.56, abs=1e-12)


def _raws(frame: LinFrameSpec) -> st.SearchStrategy[dict[str, int]]:
    return st.fixed_dictionaries({s.name: st.integers(0, s.raw_max) for s in frame.signals})


@pytest.mark.parametrize("name", [f.name for f in SPEC.frames])
@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_every_frame_encodes_and_decodes_as_ldfparser_does(name: str, data: st.DataObject) -> None:
    frame, ref = SPEC.frame(name), REFERENCE.get_unconditional_frame(name)
    raws = data.draw(_raws(frame))
    encoded = frame.encode_raw(raws)
    assert encoded == bytes(ref.encode_raw(raws))
    assert frame.decode_raw(encoded) == raws
    try:
        expected = ref.decode(bytearray(encoded))
    except ValueError:
        with pytest.raises(CodecError, match="expected a raw value"):
            frame.decode(encoded)
        return
    decoded = frame.decode(encoded)
    assert decoded == expected
    assert frame.encode(decoded) == bytes(ref.encode(expected)) == encoded


def test_signals_not_given_go_out_at_their_initial_value() -> None:
    frame = SPEC.frame("AltControl")
    assert frame.encode_raw({}) == bytes(REFERENCE.get_unconditional_frame("AltControl").encode_raw({}))
    assert frame.decode(frame.encode_raw({}))["AltTargetVoltage"] == "no_request"


def _numeric_raw(signal: LinSignalSpec) -> st.SearchStrategy[int]:
    """Raw values that carry a number: the first physical range, or a logical-only encoding's states."""
    assert signal.encoding is not None
    if signal.encoding.physical:
        return st.integers(signal.encoding.physical[0].raw_min, signal.encoding.physical[0].raw_max)
    return st.sampled_from([lv.raw for lv in signal.encoding.logical])


def _physical_raws(frame: LinFrameSpec, dbc_signals: set[str]) -> st.SearchStrategy[dict[str, int]]:
    return st.fixed_dictionaries({s.name: _numeric_raw(s) for s in frame.signals if s.name in dbc_signals})


@pytest.mark.parametrize(("name", "frame_id"), [("AltControl", 0x29), ("AltStatus", 0x11)])
@given(data=st.data())
def test_the_ldf_and_the_dbc_form_read_the_same_bytes_alike(name: str, frame_id: int, data: st.DataObject) -> None:
    dbc = cantools.database.load_file(str(DBC_PATH))
    frame, message = SPEC.frame(name), dbc.get_message_by_frame_id(frame_id)
    raws = data.draw(_physical_raws(frame, {s.name for s in message.signals}))
    assert len(raws) == len(message.signals)
    encoded = frame.encode_raw(raws)
    by_dbc = message.decode(encoded, decode_choices=False)
    for signal, raw in raws.items():
        assert by_dbc[signal] == pytest.approx(frame.signal(signal).number(raw), rel=1e-12, abs=1e-12)


def test_plant_numbers_and_raw_values() -> None:
    frame = SPEC.frame("AltControl")
    setpoint, ramp = frame.signal("AltTargetVoltage"), frame.signal("AltLrcRamp")
    assert setpoint.number(255) is None  # no_request carries no number
    assert setpoint.number(136) == pytest.approx(14.0)
    assert setpoint.number(230) is None  # no converter takes it
    assert ramp.number(0) == 0.0  # physical first: 0 s, the same as lrc_off
    assert setpoint.raw_for(20.0) == 216 and setpoint.raw_for(5.0) == 0
    assert setpoint.raw_for(math.nan) == 255 and setpoint.raw_for(math.inf) == 216
    flag = SPEC.frame("AltStatus").signal("AltStatFlagLinTimeout")
    assert (flag.number(0), flag.number(1)) == (0.0, 1.0)
    assert (flag.raw_for(1.0), flag.raw_for(0.2), flag.raw_for(7.0), flag.raw_for(-math.inf)) == (1, 0, 1, 0)
    assert flag.unit == "" and setpoint.unit == "V"


def test_strict_encoding_refuses_in_one_line_with_did_you_mean() -> None:
    frame = SPEC.frame("AltControl")
    with pytest.raises(CodecError, match=r"expected 10.6..16 V or 'no_request', but got 'no_requst' \(did you mean"):
        frame.encode({"AltTargetVoltage": "no_requst"})
    with pytest.raises(CodecError, match=r"but got 'AltTargetVolt' \(did you mean AltTargetVoltage\?\)"):
        frame.encode({"AltTargetVolt": 14.0})
    with pytest.raises(CodecError, match=r"expected 5 data bytes, but got 4"):
        frame.decode(b"\x00" * 4)


def test_mapping_references_are_checked_all_at_once() -> None:
    problems = SPEC.problems([
        SignalRef("mapping.inputs.alternator_setpoint_v", "AltControl", "AltTargetVolt"),
        SignalRef("mapping.inputs.alternator_lrc_s", "AltControll", "AltLrcRamp"),
        SignalRef("mapping.inputs.alternator_exc_limit_a", "AltControl", "AltExcLimit"),
    ])
    assert problems == [
        "mapping.inputs.alternator_setpoint_v.signal: expected a signal of LIN frame AltControl, "
        "but got 'AltTargetVolt' (did you mean AltTargetVoltage?)",
        f"mapping.inputs.alternator_lrc_s.message: expected a frame of {LDF_PATH}, "
        "but got 'AltControll' (did you mean AltControl?)",
    ]


def _broken(tmp_path: Path, *edits: tuple[str, str]) -> Path:
    text = LDF_PATH.read_text()
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "broken.ldf"
    path.write_text(text)
    return path


def test_every_problem_of_an_ldf_comes_in_one_error(tmp_path: Path) -> None:
    path = _broken(
        tmp_path,
        ("    AltLrcRamp, 8;", "    AltLrcRampe, 8;"),
        ("AltStatus delay 10 ms;\n  }\n  Diagnostic", "AltStatuss delay 10 ms;\n  }\n  Diagnostic"),
        ("AltControl: 0x29, ECU, 5", "AltControl: 0x3E, ECU, 5"),
        ("    AltExcLimit, 24;", "    AltExcLimit, 20;"),
        ("response_error = AltStatRespError;", "response_error = AltStatRespErr;"),
        ("DutyEncoding: AltDutyLin;", "DutyEncodng: AltDutyLin;"),
        ("configured_NAD = 0x10;", "configured_NAD = 0x7F;"),
    )
    with pytest.raises(ConfigError) as info:
        read_ldf(path)
    problems = info.value.problems
    assert len(problems) == 7, problems
    text = "\n".join(problems)
    assert "Frames.AltControl.AltLrcRampe: expected a signal of Signals, but got 'AltLrcRampe' " \
           "(did you mean AltLrcRamp?)" in text
    assert "Schedule_tables.Normal[1]: expected a frame of Frames, but got 'AltStatuss' " \
           "(did you mean AltStatus?)" in text
    assert "Frames.AltControl: expected a frame id in 0x00..0x3B, but got 0x3E" in text
    assert "Frames.AltControl.AltExcLimit: expected a start bit >= 24 (after AltLrcCutoffSpeed), but got 20" in text
    assert "(did you mean AltStatRespError?)" in text
    assert "(did you mean DutyEncoding?)" in text
    assert "configured_NAD: expected 0x01..0x7D, but got 0x7F" in text
    assert str(info.value).startswith(f"{path}: 7 problems:")


def test_a_syntax_error_is_one_line_with_its_position(tmp_path: Path) -> None:
    path = _broken(tmp_path, ("Slaves: REG;", "Slaves REG;"))
    with pytest.raises(ConfigError, match=r"expected LDF syntax, but got Unexpected token .* at line \d+"):
        read_ldf(path)
    with pytest.raises(ConfigError, match="expected a readable LDF file"):
        read_ldf(tmp_path / "missing.ldf")


def test_schedule_slots_start_at_the_first_frame_at_or_after_their_nominal_time() -> None:
    h = 0.0016
    table = SPEC.schedule_table("Normal")
    assert table.cycle_s == pytest.approx(0.02)
    sent: list[tuple[int, str]] = []
    for tick in range(625):  # one second on the 1.6 ms grid
        for due in table.due((tick - 1) * h, tick * h):
            sent.append((tick, due.slot.name))
    assert len(sent) == 100
    for k, (tick, name) in enumerate(sent):
        nominal_ms = 10 * k  # slots every 10 ms, alternating control and status
        assert name == ("AltControl" if k % 2 == 0 else "AltStatus")
        assert tick == math.ceil(nominal_ms / 1.6 - 1e-9), (k, tick)  # 0, 7, 13, 19, 25, ... never drifting


def test_a_lin_2_0_frame_without_a_length_gets_the_length_of_its_id_range(tmp_path: Path) -> None:
    # LIN 2.0 and older: ids 0x00-0x1F carry 2 bytes, 0x20-0x2F 4 bytes, 0x30-0x3F 8 bytes
    path = _broken(tmp_path, ('LIN_protocol_version = "2.1";', 'LIN_protocol_version = "2.0";'),
                   ('LIN_language_version = "2.1";', 'LIN_language_version = "2.0";'),
                   ("AltStatus: 0x11, REG, 4 {", "AltStatus: 0x11, REG {"),
                   ("AltControl: 0x29, ECU, 5 {", "AltControl: 0x29, ECU {"))
    with pytest.raises(ConfigError) as info:
        read_ldf(path)
    assert info.value.problems == (
        "Frames.AltControl.AltControl_Alive: expected bits inside the 4-byte frame, but got 32..35",
        "Frames.AltStatus.AltExcCurrentLin: expected bits inside the 2-byte frame, but got 16..27",
        "Frames.AltStatus.AltStatRespError: expected bits inside the 2-byte frame, but got 28..28",
    )


def test_an_unknown_protocol_version_is_refused(tmp_path: Path) -> None:
    path = _broken(tmp_path, ('LIN_protocol_version = "2.1";', 'LIN_protocol_version = "3.0";'))
    with pytest.raises(ConfigError, match=r"LIN_protocol_version: expected 1.3, 2.0, 2.1, 2.2, ISO17987 or J2602, "
                                          r"but got '3.0'"):
        read_ldf(path)


def test_a_stored_parse_tree_reads_the_same_and_a_changed_file_is_parsed_anew(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(tmp_path / "cache"))
    ldf = tmp_path / "reg.ldf"
    ldf.write_bytes(LDF_PATH.read_bytes())
    first = read_ldf(ldf)  # parsed, stored
    assert len(list((tmp_path / "cache").glob("ldf-tree-*.json"))) == 1
    calls: list[str] = []
    parse = ldfparser.parse_ldf_to_dict

    def counted(path: str, encoding: str) -> object:
        calls.append(path)
        return parse(path, encoding=encoding)

    monkeypatch.setattr(ldfparser, "parse_ldf_to_dict", counted)
    assert read_ldf(ldf) == first  # from the store: not parsed
    assert dataclasses.replace(first, source=SPEC.source) == SPEC
    assert calls == []
    ldf.write_text(LDF_PATH.read_text(encoding="utf-8").replace('"2.1";\nLIN_language', '"2.0";\nLIN_language'),
                   encoding="utf-8")
    read_ldf(ldf)
    assert calls == [str(ldf)]  # other bytes: parsed again
