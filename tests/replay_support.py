"""Shared by the replay and validation tests: an emulated ECU's traffic written to a log."""

from __future__ import annotations

import random
from collections.abc import Callable
from pathlib import Path

import can

from auxhil.bus.codec import Codec
from auxhil.ecu import EcuEmulator
from auxhil.plant.plant import build_plant
from auxhil.scenario import Scenario, scenario_from_data

#: steps on the 10/20/50 ms grids and on the 1.6 ms frame grid (0.8 s = 500 frames, 1.6 s = 1000)
SCENARIO = {
    "duration_s": 2.4,
    "inputs": {
        "engine_speed_rpm": [[0, 900], [1.6, 900], [1.6, 2200]],
        "electrical_load_w": [[0, 800], [0.8, 800], [0.8, 2000]],
        "ac_clutch": 1,
        "ac_duty": 0.6004,  # quantised by the DBC to 0.600
        "pump_valve_duty": 0.5,
    },
}


def scenario() -> Scenario:
    return scenario_from_data(SCENARIO)


def quantised_scenario(codec: Codec) -> Scenario:
    """The scenario with every constant input as the DBC carries it (what a replay can at best see)."""
    data = {"duration_s": SCENARIO["duration_s"], "inputs": dict(SCENARIO["inputs"])}
    data["inputs"]["ac_duty"] = round(0.6004 / 0.001) * 0.001
    return scenario_from_data(data)


def write_ecu_log(
    path: Path,
    sc: Scenario | None = None,
    jitter: Callable[[int], float] | None = None,
    extra: Callable[[int, float], list[can.Message]] | None = None,
) -> Path:
    """The emulated ECU's frames for ``sc`` written to ``path`` (format by extension).

    ``jitter(tick)`` adds to each frame's timestamp (a real-time recording's lateness);
    ``extra(tick, t)`` adds frames of its own (e.g. measured signals).
    """
    sc = sc or scenario()
    codec = Codec.from_config(sc.config, build_plant(sc.config).output_names)
    ecu = EcuEmulator(sc, codec, stagger=False)  # every command at t = 0, as `simulate` applies them
    h = sc.config.runtime.frame_s
    frames: list[can.Message] = []
    for tick in range(ecu.ticks(h)):
        for role, msg in ecu.frames_due(tick, h):
            msg.channel = 0 if role == "main" else 1
            if jitter is not None:
                msg.timestamp += jitter(tick)
            frames.append(msg)
        if extra is not None:
            frames.extend(extra(tick, tick * h))
    frames.sort(key=lambda m: m.timestamp)
    with can.Logger(str(path)) as writer:
        for msg in frames:
            writer.on_message_received(msg)
    return path


def seeded_jitter(max_s: float, seed: int = 7) -> Callable[[int], float]:
    rng = random.Random(seed)
    return lambda _tick: rng.uniform(0.0, max_s)
