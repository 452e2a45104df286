"""AUTOSAR E2E P02/P05 against the specification's CRC check values, bitwise references and cantools."""

from __future__ import annotations

import random

import cantools
import crccheck
import pytest
from cantools.autosar.end_to_end import (
    check_profile2_crc,
    check_profile5_crc,
    compute_profile2_crc,
    compute_profile5_crc,
)
from hypothesis import given
from hypothesis import strategies as st

from auxhil.bus.e2e import (
    Checker,
    E2ECheck,
    E2ELayout,
    E2EProfile,
    E2ESpec,
    E2EStatus,
    Protector,
    e2e_spec,
    find_layout,
)
from auxhil.errors import CodecError


def crc8_h2f(data: bytes) -> int:
    """CRC-8H2F from its definition: polynomial 0x2F, initial 0xFF, not reflected, final XOR 0xFF."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x2F) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE from its definition: polynomial 0x1021, initial 0xFFFF, not reflected, no final XOR."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


# The AUTOSAR CRC library's check values (SWS CRC Library, CRC8H2F and CRC16 tables)
AUTOSAR_VECTORS = [
    # data, CRC8H2F, CRC-16/CCITT-FALSE
    (bytes.fromhex("00000000"), 0x12, 0x84C0),
    (bytes.fromhex("F20183"), 0xC2, 0xD374),
    (bytes.fromhex("0FAA0055"), 0xC6, 0x2023),
    (bytes.fromhex("00FF5511"), 0x77, 0xB8F9),
    (bytes.fromhex("332255AABBCCDDEEFF"), 0x11, 0xF53F),
    (bytes.fromhex("926B55"), 0x33, 0x0745),
    (bytes.fromhex("FFFFFFFF"), 0x6C, 0x1D0F),
]


def test_the_reference_crcs_give_the_check_values() -> None:
    assert crc8_h2f(bytes(range(0x31, 0x3A))) == 0xDF  # "123456789"
    assert crc16_ccitt_false(b"123456789") == 0x29B1
    for data, crc8, crc16 in AUTOSAR_VECTORS:
        assert crc8_h2f(data) == crc8, data.hex()
        assert crc16_ccitt_false(data) == crc16, data.hex()
        assert crccheck.crc.Crc8Autosar.calc(data) == crc8
        assert crccheck.crc.Crc16CcittFalse.calc(data) == crc16


P02_IDS = tuple(range(0x10, 0x20))
P02 = E2ESpec("ECU_AcCommand", E2EProfile.P02, P02_IDS, length=8)
P05 = E2ESpec("SIM_Torques", E2EProfile.P05, (0x1234,), length=8)


@given(payload=st.binary(min_size=8, max_size=8), counter=st.integers(0, 15))
def test_p02_crc_is_crc8h2f_over_the_payload_after_byte_0_and_the_counters_data_id(payload: bytes,
                                                                                 counter: int) -> None:
    frame = P02.apply(payload, counter)
    assert frame[1] & 0x0F == counter and frame[1] & 0xF0 == payload[1] & 0xF0  # the high nibble is left alone
    assert frame[2:] == payload[2:]
    assert frame[0] == crc8_h2f(frame[1:] + bytes([P02_IDS[counter]]))
    assert check_profile2_crc(frame, P02_IDS[counter])


@given(payload=st.binary(min_size=8, max_size=8), counter=st.integers(0, 255))
def test_p05_crc_is_crc16_over_the_payload_after_the_crc_and_the_data_id_low_byte_first(payload: bytes,
                                                                                      counter: int) -> None:
    frame = P05.apply(payload, counter)
    assert frame[2] == counter and frame[3:] == payload[3:]
    assert frame[0] | frame[1] << 8 == crc16_ccitt_false(frame[2:] + bytes([0x34, 0x12]))
    assert check_profile5_crc(frame, 0x1234)


def test_a_p05_frame_worked_through() -> None:
    # payload after the CRC: counter 0x00, then 00 00 00 00 00; then the data id 0x1234 low byte first
    frame = Protector(P05).protect(bytes(8))
    assert frame[2:] == bytes(6)
    crc = crc16_ccitt_false(bytes(6) + b"\x34\x12")
    assert frame[:2] == bytes([crc & 0xFF, crc >> 8])


@pytest.mark.parametrize(("spec", "modulus"), [(P02, 16), (P05, 256)])
def test_the_protector_counts_by_one_and_wraps_as_the_profile_says(spec: E2ESpec, modulus: int) -> None:
    protector = Protector(spec)
    counters = [spec.counter_of(protector.protect(bytes(8))) for _ in range(modulus + 3)]
    assert counters == [*range(modulus), 0, 1, 2]


@pytest.mark.parametrize("spec", [P02, P05])
def test_a_checker_accepts_a_protected_stream_through_the_wrap(spec: E2ESpec) -> None:
    protector, checker = Protector(spec), Checker(spec)
    results = [checker.check(protector.protect(bytes([0, 0, 0, 7, 7, 7, 7, 7])), 0.01 * i) for i in range(300)]
    assert all(r.status is E2EStatus.OK and r.usable for r in results)
    assert checker.counts[E2EStatus.OK] == 300 and checker.failed == 0


def _stream(spec: E2ESpec, counters: list[int]) -> list[bytes]:
    return [spec.apply(bytes(8), c) for c in counters]


def test_a_bad_crc_is_counted_and_not_used() -> None:
    checker = Checker(P05)
    good = _stream(P05, [0, 1, 2])
    bad = bytearray(good[1])
    bad[5] ^= 0x01  # one bit of the data flipped on the way
    assert checker.check(good[0], 0.0) == E2ECheck(E2EStatus.OK, 0)
    result = checker.check(bad, 0.01)
    assert (result.status, result.usable) == (E2EStatus.WRONG_CRC, False)
    assert checker.last_counter == 0  # a frame with a wrong CRC does not move the counter
    assert checker.check(good[1], 0.02).status is E2EStatus.OK
    assert checker.counts[E2EStatus.WRONG_CRC] == 1 and checker.failed == 1


def test_repetition_and_counter_jumps() -> None:
    checker = Checker(P02)
    statuses = [checker.check(f, 0.0).status for f in _stream(P02, [14, 15, 15, 1, 2, 9, 10])]
    assert statuses == [
        E2EStatus.OK, E2EStatus.OK,
        E2EStatus.REPEATED,  # delta 0
        E2EStatus.WRONG_SEQUENCE,  # 15 -> 1: delta 2 > max_delta_counter 1
        E2EStatus.OK,  # re-synchronised on 1
        E2EStatus.WRONG_SEQUENCE,
        E2EStatus.OK,
    ]
    assert checker.failed == 3
    lenient = Checker(E2ESpec("ECU_AcCommand", E2EProfile.P02, P02_IDS, 8, max_delta_counter=3))
    statuses = [lenient.check(f, 0.0).status for f in _stream(P02, [0, 3, 7])]
    assert statuses == [E2EStatus.OK, E2EStatus.OK_SOME_LOST, E2EStatus.WRONG_SEQUENCE]
    assert E2EStatus.OK_SOME_LOST.usable


def test_a_wrong_length_is_not_used() -> None:
    checker = Checker(P05)
    assert checker.check(bytes(7), 0.0) == E2ECheck(E2EStatus.WRONG_LENGTH, None)
    assert checker.counts[E2EStatus.WRONG_LENGTH] == 1


def test_the_timeout_runs_from_the_last_usable_frame_and_counts_once_per_episode() -> None:
    spec = E2ESpec("SIM_Torques", E2EProfile.P05, (0x1234,), 8, timeout_s=0.1)
    checker = Checker(spec)
    frames = _stream(spec, [0, 0, 0, 1])
    assert checker.poll(0.05) is None
    assert checker.poll(0.11) is E2EStatus.NO_NEW_DATA  # nothing since the start
    checker.check(frames[0], 0.2)
    assert checker.poll(0.3) is None
    checker.check(frames[1], 0.25)  # repeated: does not hold the timeout off
    checker.check(frames[2], 0.29)
    assert checker.poll(0.31) is E2EStatus.NO_NEW_DATA
    assert checker.poll(0.40) is E2EStatus.NO_NEW_DATA
    assert checker.counts[E2EStatus.NO_NEW_DATA] == 2  # two episodes
    checker.check(frames[3], 0.41)
    assert checker.poll(0.45) is None
    assert Checker(P05).poll(1e9) is None  # no timeout configured


DBC = """VERSION ""
BS_:
BU_: ECU SIM
BO_ 544 SIM_Torques: 8 SIM
 SG_ Torques_Crc : 0|16@1+ (1,0) [0|65535] "" ECU
 SG_ Torques_Counter : 16|8@1+ (1,0) [0|255] "" ECU
 SG_ AcTorque : 24|12@1+ (0.1,0) [0|409.5] "Nm" ECU
BO_ 256 ECU_Command: 8 ECU
 SG_ Cmd_Crc : 0|8@1+ (1,0) [0|255] "" SIM
 SG_ Cmd_Counter : 8|4@1+ (1,0) [0|15] "" SIM
BO_ 257 ECU_Misplaced: 8 ECU
 SG_ Cmd_Crc : 8|8@1+ (1,0) [0|255] "" SIM
"""


def test_the_crc_and_counter_signals_are_found_where_the_profile_puts_them() -> None:
    db = cantools.database.load_string(DBC, "dbc")
    assert find_layout("k", P05, db.get_message_by_name("SIM_Torques")) == (
        E2ELayout("Torques_Crc", "Torques_Counter"), [])
    assert find_layout("k", P02, db.get_message_by_name("ECU_Command")) == (E2ELayout("Cmd_Crc", "Cmd_Counter"), [])
    layout, problems = find_layout("mapping.inputs.ac_duty.e2e", P02, db.get_message_by_name("ECU_Misplaced"))
    assert layout is None
    assert problems == [
        "mapping.inputs.ac_duty.e2e: expected an unsigned little-endian 8-bit CRC signal at bit 0 of ECU_Misplaced "
        "for P02, but got none",
        "mapping.inputs.ac_duty.e2e: expected an unsigned little-endian 4-bit counter signal at bit 8 of "
        "ECU_Misplaced for P02, but got none",
    ]


def test_mapping_entries_become_specs() -> None:
    spec, problems = e2e_spec("k", "SIM_Torques", 8, {"profile": "P05", "data_id": 0x1234, "timeout_s": 0.1})
    assert problems == [] and spec == E2ESpec("SIM_Torques", E2EProfile.P05, (0x1234,), 8, 1, 0.1)
    spec, problems = e2e_spec("k", "ECU_Command", 8, {"profile": "P02", "data_ids": list(P02_IDS),
                                                      "max_delta_counter": 2})
    assert problems == [] and spec is not None and spec.data_ids == P02_IDS and spec.max_delta_counter == 2


def test_every_problem_of_a_mapping_entry_in_one_list_with_did_you_mean() -> None:
    key = "mapping.outputs.SIM_Torques.e2e"
    spec, problems = e2e_spec(key, "SIM_Torques", 8, {"profile": "P5", "data_idd": 3, "timeout_s": -1})
    assert spec is None
    assert problems == [
        f"{key}.data_idd: expected one of profile, data_ids, data_id, max_delta_counter, timeout_s, "
        "but got an unknown key (did you mean data_id?)",
        f"{key}.profile: expected one of P02, P05, but got 'P5' (did you mean P05?)",
        f"{key}.timeout_s: expected a time in (0, 3600] s or null, but got -1",
    ]
    _, problems = e2e_spec(key, "X", 8, {"profile": "P02", "data_ids": [1, 2, 3]})
    assert problems == [f"{key}.data_ids: expected a list of 16 integers 0..255 (one per counter value), "
                        "but got [1, 2, 3]"]
    _, problems = e2e_spec(key, "X", 3, {"profile": "P05", "data_id": 70000, "max_delta_counter": 0})
    assert problems == [
        f"{key}.max_delta_counter: expected an integer 1..255, but got 0",
        f"{key}.data_id: expected an integer 0..65535, but got 70000",
        f"{key}: expected a message of at least 4 bytes for P05, but got 3",
    ]


def test_a_bad_spec_is_refused() -> None:
    with pytest.raises(CodecError, match=r"expected 16 data id\(s\) in 0..0xFF for P02, but got \[1\]"):
        E2ESpec("X", E2EProfile.P02, (1,), 8)
    with pytest.raises(CodecError, match="expected 8 bytes to protect, but got 7"):
        P05.apply(bytes(7), 0)


def test_the_table_crcs_equal_cantools_on_every_byte_every_data_id_and_random_payloads() -> None:
    p02 = E2ESpec("m", E2EProfile.P02, tuple(range(0xF0, 0x100)), 8)
    rng = random.Random(7)
    payloads = [bytes([0, b, b, 0xFF - b]) + bytes(4) for b in range(256)]
    payloads += [bytes(rng.randrange(256) for _ in range(rng.choice((4, 8, 16, 64)))) for _ in range(500)]
    for data in payloads:
        data_id = rng.randrange(0x10000)
        p05 = E2ESpec("m", E2EProfile.P05, (data_id,), len(data))
        assert p05.compute_crc(data) == compute_profile5_crc(data, data_id)
        assert E2ESpec("m", E2EProfile.P02, p02.data_ids, len(data)).compute_crc(data) == compute_profile2_crc(
            data, p02.data_ids[data[1] & 0x0F])
    for data_id in range(256):  # every 8-bit data id of P02, every 16-bit one's low and high byte of P05
        spec = E2ESpec("m", E2EProfile.P02, (data_id,) * 16, 8)
        assert spec.compute_crc(payloads[data_id]) == compute_profile2_crc(payloads[data_id], data_id)
        wide = E2ESpec("m", E2EProfile.P05, (data_id << 8 | (255 - data_id),), 8)
        wide_id = data_id << 8 | (255 - data_id)
        assert wide.compute_crc(payloads[data_id]) == compute_profile5_crc(payloads[data_id], wide_id)
