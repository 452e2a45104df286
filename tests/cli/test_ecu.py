"""``auxhil ecu``: sends each command message at its cycle time for the scenario's duration."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from auxhil.bus.codec import Codec
from auxhil.cli import main
from auxhil.config import DEFAULT_CONFIG, load_config
from auxhil.plant.plant import build_plant


def test_ecu_sends_every_command_message_on_its_cycle_for_the_duration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "short.yaml"
    duration = 0.4
    scenario.write_text(
        f"duration_s: {duration}\nfidelity: hil\nconfig: {DEFAULT_CONFIG}\ninputs:\n  engine_speed_rpm: 1500\n",
        encoding="utf-8",
    )
    assert main(["ecu", str(scenario), "--channel", "ecu-cli-test"]) == 0
    err = capsys.readouterr().err
    sent = int(re.search(r"ecu stopped \(requested\): sent (\d+) frames", err).group(1))  # type: ignore[union-attr]
    config = load_config()
    codec = Codec.from_config(config, build_plant(config).output_names)
    frames = round(duration / config.runtime.frame_s)
    expected = sum(
        math.floor((frames - 1) * config.runtime.frame_s / (rx.message.cycle_time / 1000.0) + 1e-9) + 1
        for rx in codec.command_messages
    )
    # never more than the cycle grid allows; fewer only if the machine stalled the real-time
    # process for more than a cycle (the grid sends once after a stall, never a burst)
    assert 0.8 * expected <= sent <= expected


def test_ecu_refuses_a_missing_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ecu", "no/such/scenario.yaml"]) == 1
    assert capsys.readouterr().err.startswith("error: ")
