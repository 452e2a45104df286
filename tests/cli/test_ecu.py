"""``auxhil ecu``: sends each command message at its cycle time for the scenario's duration."""

from __future__ import annotations

import math
from pathlib import Path

import can
import pytest

from auxhil.bus.codec import Codec
from auxhil.cli import main
from auxhil.cli.ecu import play
from auxhil.config import DEFAULT_CONFIG, load_config
from auxhil.plant.plant import build_plant
from auxhil.runtime.clock import FakeClock
from auxhil.scenario import load_scenario

DURATION = 0.4


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "short.yaml"
    path.write_text(
        f"duration_s: {DURATION}\nfidelity: hil\nconfig: {DEFAULT_CONFIG}\ninputs:\n  engine_speed_rpm: 1500\n",
        encoding="utf-8",
    )
    return path


def test_every_command_message_goes_out_on_its_cycle_for_the_duration(scenario: Path) -> None:
    config = load_config(None, {"bus.channel": "ecu-play"})
    codec = Codec.from_config(config, build_plant(config).output_names)
    with can.Bus(interface="virtual", channel="ecu-play") as listener:
        sent, dropped, _, reason = play(load_scenario(scenario), config, FakeClock())
        got: dict[int, int] = {}
        while (msg := listener.recv(0)) is not None:
            got[msg.arbitration_id] = got.get(msg.arbitration_id, 0) + 1
    frames = round(DURATION / config.runtime.frame_s)
    for rx in codec.command_messages:
        cycle_s = rx.message.cycle_time / 1000.0
        expected = math.floor((frames - 1) * config.runtime.frame_s / cycle_s + 1e-9) + 1
        # +-1: the grid may start a few frames late (a phase that spreads one sender's messages)
        assert abs(got[rx.message.frame_id] - expected) <= 1, rx.message.name
    assert sent == sum(got.values()) and dropped == 0
    assert reason == "requested"


def test_cli_plays_in_real_time_and_ends(scenario: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ecu", str(scenario), "--channel", "ecu-cli-test"]) == 0
    assert "ecu stopped (requested): sent" in capsys.readouterr().err


def test_ecu_refuses_a_missing_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ecu", "no/such/scenario.yaml"]) == 1
    assert capsys.readouterr().err.startswith("error: ")
