"""The benchmarks' like-for-like overrides: a valid configuration that puts the pre-refactor bus traffic on the bus."""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import can
import pytest

from auxhil.config import load_config
from auxhil.runtime.clock import FakeClock
from auxhil.runtime.daemon import Daemon
from auxhil.runtime.notify import Notifier
from auxhil.scenario import scenario_from_data

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from treeopts import PHYSICS_OFF, like_for_like

#: frames per second of ``auxhil bench``'s daemon with its built-in ECU in the pre-refactor tree 6d85dd9:
#: (id, remote frame) -> count, taken from a virtual-bus listener over 625 frames of that tree
PRE_REFACTOR_TRAFFIC = {
    (0x100, False): 100, (0x110, False): 50, (0x120, False): 50, (0x130, False): 20,  # ECU, operator
    (0x29, False): 50,  # the LIN set point, cyclic in the DBC form
    (0x200, False): 100, (0x201, False): 100, (0x210, False): 100, (0x211, False): 50,  # simulator
    (0x220, False): 50, (0x230, False): 50, (0x11, False): 50,
    (0x2F0, False): 10, (0x2F1, False): 10,  # status and diagnostics
}


def _traffic(overrides: list[str], channel: str) -> tuple[collections.Counter[tuple[int, bool]], dict[str, float]]:
    config = load_config(None, [*overrides, "bus.interface=virtual", f"bus.channel={channel}"])
    drive = scenario_from_data({"duration_s": 2.0, "inputs": {"engine_speed_rpm": 2000, "alternator_setpoint_v": 14.6}})
    daemon = Daemon(config, ecu=drive, clock=FakeClock(), notifier=Notifier({}))
    spy = can.Bus(interface="virtual", channel=channel)
    seen: collections.Counter[tuple[int, bool]] = collections.Counter()
    try:
        daemon.start()
        daemon.step_frames(625)  # 1 s
        while (msg := spy.recv(0)) is not None:
            seen[(msg.arbitration_id, msg.is_remote_frame)] += 1
        outputs = dict(daemon.outputs)
    finally:
        daemon.close()
        spy.shutdown()
    return seen, outputs


def test_like_for_like_sends_the_pre_refactor_frames_at_their_rates() -> None:
    seen, outputs = _traffic(like_for_like(None), "lfl-traffic")
    assert dict(seen) == PRE_REFACTOR_TRAFFIC
    # the LIN set point still reaches the regulator through the DBC form's message
    assert outputs["alt_setpoint_active_v"] == pytest.approx(14.6, abs=0.05)


def test_the_shipped_configuration_sends_more_than_like_for_like() -> None:
    seen, _ = _traffic(PHYSICS_OFF, "lfl-shipped")
    extra = {key: n for key, n in seen.items() if key not in PRE_REFACTOR_TRAFFIC}
    # the LDF schedule's header for the status frame, and the torques message the E2E layout split off
    assert extra == {(0x11, True): 50, (0x202, False): 100}
