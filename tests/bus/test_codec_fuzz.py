"""Property tests: random frames at the receive path never raise, inputs stay finite and in range."""

from __future__ import annotations

import math

import can
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auxhil.bus.codec import Codec
from auxhil.signals import INPUTS

SUBSCRIBED = [0x100, 0x110, 0x120, 0x130, 0x29]

frames = st.builds(
    dict,
    arbitration_id=st.one_of(st.sampled_from(SUBSCRIBED), st.integers(0, 0x1FFFFFFF)),
    is_extended_id=st.booleans(),
    is_remote_frame=st.booleans(),
    is_error_frame=st.booleans(),
    is_fd=st.booleans(),
    data=st.binary(min_size=0, max_size=64),
    role=st.sampled_from(["main", "lin", "other"]),
    dt=st.floats(0.0, 0.05),
)


def _assert_sane(codec: Codec, u: dict[str, float]) -> None:
    for name, value in u.items():
        assert math.isfinite(value) or (name == "ac_torque_limit_nm" and value == math.inf), (name, value)
        sig = INPUTS[name]
        assert sig.minimum <= value <= sig.maximum, (name, value)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(batch=st.lists(frames, min_size=1, max_size=40))
def test_random_frames_never_raise_and_inputs_stay_finite(codec: Codec, batch: list[dict]) -> None:
    now = 0.0
    for f in batch:
        role = f.pop("role")
        now += f.pop("dt")
        if not f["is_extended_id"]:
            f["arbitration_id"] &= 0x7FF
        msg = can.Message(check=False, **f)
        codec.feed(msg, now, role)
        _assert_sane(codec, codec.inputs(now))
    c = codec.counters
    assert c.frames >= len(batch)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(payload=st.binary(min_size=8, max_size=8), alive=st.integers(0, 15))
def test_any_payload_of_the_right_length_decodes_into_range(codec: Codec, payload: bytes, alive: int) -> None:
    for frame_id in (0x100, 0x110, 0x130):
        codec.feed(can.Message(arbitration_id=frame_id, is_extended_id=False, data=payload), 0.0)
    u = codec.inputs(0.0)
    _assert_sane(codec, u)
    assert codec.counters.decode_errors == 0


def test_a_message_object_that_is_not_a_frame_is_counted_not_raised(codec: Codec) -> None:
    codec.feed(object(), 0.0)  # type: ignore[arg-type]
    assert codec.counters.decode_errors == 1
