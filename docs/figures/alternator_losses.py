"""docs/alternator/alternator_efficiency.png and alternator_iso8854.png: efficiency, losses, cold and hot output.

Full excitation at the ISO 8854 test voltage (13.5 V), 25 C air, from the hil model's pieces
(:func:`auxhil.devices.alternator.rating.full_excitation_point`): cold (every node at the air's temperature)
and hot (the temperatures stabilised at each speed).  ``--json`` prints the points instead of plotting.

Usage: ``.venv/bin/python docs/figures/alternator_losses.py [--json]`` from the repository root.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from auxhil.config import DEFAULT_CONFIG, read_yaml
from auxhil.devices.alternator import max_rotor_speed_rad_s, params_from_data
from auxhil.devices.alternator.hilmap import bridge_map
from auxhil.devices.alternator.rating import RatedPoint, full_excitation_point

OUT = Path(__file__).resolve().parent.parent / "alternator"
SPEEDS_RPM = [1200.0, 1250.0, 1300.0, 1350.0, 1400.0, 1500.0, 1650.0, 1800.0, 2000.0, 2250.0, 2500.0, 3000.0,
              3500.0, 4000.0, 5000.0, 6000.0, 7000.0, 8000.0, 10000.0, 12000.0, 15000.0, 18000.0]


def _row(p: RatedPoint) -> dict[str, float]:
    c = p.cycle
    w = c.omega_m
    return {
        "rotor_rpm": p.rotor_rpm, "current_a": p.current_a, "efficiency": p.efficiency,
        "mechanical_w": p.mechanical_w, "stator_copper_w": c.copper_loss_w, "field_copper_w": p.field_loss_w,
        "iron_w": c.iron_loss_w, "stray_w": c.stray_loss_w, "rectifier_w": c.diode_loss_w,
        "friction_windage_w": c.torque_friction_nm * w, "stator_c": p.temperatures.stator_c,
        "rotor_c": p.temperatures.rotor_c, "diode_c": p.temperatures.diode_c,
    }


def curves() -> dict[str, list[dict[str, float]]]:
    machine = params_from_data(read_yaml(DEFAULT_CONFIG), str(DEFAULT_CONFIG)).machine
    bmap = bridge_map(machine, max_rotor_speed_rad_s(3.0))
    return {
        kind: [_row(full_excitation_point(machine, bmap, s, hot=kind == "hot")) for s in SPEEDS_RPM]
        for kind in ("cold", "hot")
    }


def plot(data: dict[str, list[dict[str, float]]]) -> None:
    import matplotlib  # noqa: PLC0415 - the plot extra, only when plotting

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    rpm = [r["rotor_rpm"] for r in data["hot"]]
    hot = data["hot"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    for kind, style in (("hot", "-"), ("cold", "--")):
        ax1.plot(rpm, [100.0 * max(r["efficiency"], 0.0) for r in data[kind]], style, label=f"efficiency, {kind}")
    ax1.axhspan(60.0, 70.0, color="0.9", label="claw-pole peak band 60-70 %")
    ax1.set_ylabel("efficiency, %")
    ax1.set_ylim(0.0, 80.0)
    ax1.grid(True)
    ax1.legend(loc="upper right")
    ax1.set_title("Full excitation at 13.5 V, 25 C air: net output / shaft input")
    parts = [("stator_copper_w", "stator copper"), ("field_copper_w", "field copper"), ("rectifier_w", "rectifier"),
             ("iron_w", "iron"), ("stray_w", "stray load"), ("friction_windage_w", "friction and windage")]
    ax2.stackplot(rpm, [[r[k] for r in hot] for k, _ in parts], labels=[name for _, name in parts])
    ax2.plot(rpm, [r["current_a"] * 13.5 for r in hot], "k-", label="net output")
    ax2.set_xlabel("rotor speed, rpm")
    ax2.set_ylabel("power (hot), W")
    ax2.grid(True)
    ax2.legend(loc="upper left", fontsize="small")
    fig.tight_layout()
    OUT.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT / "alternator_efficiency.png", dpi=100)
    plt.close(fig)

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for kind, style in (("cold", "--"), ("hot", "-")):
        ax1.plot(rpm, [r["current_a"] for r in data[kind]], style, label=f"{kind} (ISO 8854)")
    ax1.set_ylabel("output current at 13.5 V, A")
    ax1.grid(True)
    ax1.legend(loc="lower right")
    ax1.set_title("Output current at full excitation, cold and hot")
    for key, name in (("stator_c", "stator"), ("rotor_c", "rotor"), ("diode_c", "rectifier")):
        ax2.plot(rpm, [r[key] for r in hot], label=name)
    ax2.set_xlabel("rotor speed, rpm")
    ax2.set_ylabel("hot temperature, C")
    ax2.grid(True)
    ax2.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(OUT / "alternator_iso8854.png", dpi=100)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the points as JSON instead of plotting")
    args = parser.parse_args()
    data = curves()
    if args.json:
        sys.stdout.write(json.dumps(data, indent=1) + "\n")
    else:
        plot(data)


if __name__ == "__main__":
    main()
