"""``auxhil run`` and ``auxhil ecu`` as two processes: udp_multicast in a private network namespace, vcan0."""

from __future__ import annotations

import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import can
import cantools
import pytest

from .procs import ROOT, env

GROUP = "239.74.163.2"  # python-can's default IPv4 multicast group; only ever inside the namespace


def _scenario(tmp_path: Path) -> Path:
    path = tmp_path / "steady.yaml"
    path.write_text(
        f"duration_s: 3.0\nfidelity: hil\nconfig: {ROOT / 'config' / 'default.yaml'}\n"
        "inputs:\n  engine_speed_rpm: 2100\n  electrical_load_w: 1500\n  ac_clutch: 0\n",
        encoding="utf-8",
    )
    return path


def _check_record(record: Path) -> None:
    db = cantools.database.load_file(ROOT / "dbc" / "auxhil.dbc")
    engine_cmd = db.get_message_by_name("ECU_EngineData")
    engine_sim = db.get_message_by_name("SIM_Engine")
    with can.LogReader(record) as reader:
        frames = list(reader)
    commands = [f for f in frames if f.arbitration_id == engine_cmd.frame_id]
    answers = [f for f in frames if f.arbitration_id == engine_sim.frame_id]
    assert len(commands) > 100, "the daemon did not receive the ECU's 10 ms engine frames"
    assert answers
    speeds = [engine_sim.decode(f.data)["EngineSpeedSim"] for f in answers]
    # the simulator answers with the engine speed the other process commanded (within the DBC's scaling)
    assert max(speeds) == pytest.approx(2100, abs=1)


def _unshare_ok() -> str | None:
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "unshare or ip not installed"
    probe = subprocess.run(
        ["unshare", "--net", "sh", "-c", "ip link set lo up && ip route add 224.0.0.0/4 dev lo"],
        capture_output=True, text=True, check=False,
    )
    if probe.returncode != 0:
        return f"unshare --net is not allowed here: {probe.stderr.strip()}"
    return None


@pytest.mark.netns
def test_run_and_ecu_over_udp_multicast_in_a_private_network_namespace(tmp_path: Path) -> None:
    reason = _unshare_ok()
    if reason:
        pytest.skip(reason)
    pytest.importorskip("msgpack", reason="python-can's udp_multicast needs msgpack (python-can[multicast])")
    record = tmp_path / "cross.log"
    py = shlex.quote(sys.executable)
    bus = f"--interface udp_multicast --channel {GROUP}"
    script = (
        "set -e; ip link set lo up; ip route add 224.0.0.0/4 dev lo; "
        f"{py} -m auxhil run --no-ecu {bus} --duration 6 --quiet --record {shlex.quote(str(record))} & "
        "daemon=$!; sleep 1.5; "
        f"{py} -m auxhil ecu {shlex.quote(str(_scenario(tmp_path)))} {bus}; "
        "wait $daemon"
    )
    proc = subprocess.run(
        ["unshare", "--net", "sh", "-c", script], cwd=ROOT, env=env(), capture_output=True, text=True,
        timeout=120, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "ecu stopped (requested)" in proc.stderr
    _check_record(record)


@pytest.mark.vcan
def test_run_and_ecu_over_socketcan_vcan0(tmp_path: Path) -> None:
    if not Path("/sys/class/net/vcan0").exists():
        pytest.skip("no vcan0 interface on this machine (this kernel has no CAN: see docs/daemon.md to create one)")
    record = tmp_path / "vcan.log"
    bus = ["--interface", "socketcan", "--channel", "vcan0"]
    daemon = subprocess.Popen(
        [sys.executable, "-m", "auxhil", "run", "--no-ecu", *bus, "--duration", "6", "--quiet",
         "--record", str(record)],
        cwd=ROOT, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        ecu = subprocess.run(
            [sys.executable, "-m", "auxhil", "ecu", str(_scenario(tmp_path)), *bus],
            cwd=ROOT, env=env(), capture_output=True, text=True, timeout=60, check=False,
        )
        assert ecu.returncode == 0, ecu.stderr
    finally:
        _, err = daemon.communicate(timeout=60)
    assert daemon.returncode == 0, err
    _check_record(record)
