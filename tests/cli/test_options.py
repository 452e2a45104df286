"""python-can and cantools habits across the command line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import can.io.mf4
import pytest

from auxhil import lazymf4
from auxhil.cli import build_parser, chosen_subcommand, main
from auxhil.cli.bench import format_table
from auxhil.cli.options import load_with_options, overrides_of
from auxhil.config import load_config
from auxhil.errors import ConfigError
from auxhil.runtime.busparams import BusParams
from auxhil.runtime.daemon import Daemon

ROOT = Path(__file__).resolve().parents[2]
FORD = ROOT / "examples" / "ford"


def test_bus_flags_spell_as_python_can_tools_do() -> None:
    args = build_parser().parse_args(
        ["run", "-i", "socketcan", "-c", "can1", "-b", "250000", "--fd", "--data-bitrate", "2000000",
         "--bus-kwargs", "receive_own_messages=true", "--bus-kwargs", "sjw_abr=4", "-v", "--debug"]
    )
    assert overrides_of(args) == {
        "bus.interface": "socketcan", "bus.channel": "can1", "bus.bitrate": 250000, "bus.fd": True,
        "bus.data_bitrate": 2000000, "bus.kwargs": {"receive_own_messages": True, "sjw_abr": 4},
    }
    assert args.verbose == 1 and args.debug  # -v and --debug after the subcommand
    bus = load_with_options(args).section("bus", BusParams)
    assert bus.open_kwargs(bus.interface, bus.channel) == {
        "receive_own_messages": True, "sjw_abr": 4, "interface": "socketcan", "channel": "can1", "bitrate": 250000,
        "fd": True, "data_bitrate": 2000000,
    }
    assert build_parser().parse_args(["check", "-vv"]).verbose == 2
    assert build_parser().parse_args(["-v", "check"]).verbose == 1  # before it, as ever


def test_dbc_adds_a_database_and_check_sees_the_collision(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "--dbc", str(FORD / "ford_lincoln_base_pt.dbc")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mapping.databases[1]: expected frame ids no other database" in err


def test_an_fd_database_needs_an_fd_bus(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(FORD / "ford.yaml")]) == 0
    assert main(["check", str(FORD / "ford.yaml"), "--set", "bus.fd=false"]) == 1
    assert "bus.fd: expected true since the mapping's messages EngVehicleSpThrottle, Compressor_Req_FD1, " \
           "Engine_Clutch_Data are CAN FD, but got false" in capsys.readouterr().err


def test_the_daemon_refuses_a_classic_bus_for_fd_messages() -> None:
    with pytest.raises(ConfigError, match=r"bus.fd: expected true"):
        Daemon(load_config(FORD / "ford.yaml", {"bus.fd": False}))


def test_loop_means_the_same_in_ecu_and_replay() -> None:
    p = build_parser()
    for cmd in (["ecu", "drive_cycle"], ["replay", "x.asc"]):
        assert p.parse_args(cmd).loop == 1
        assert p.parse_args([*cmd, "--loop"]).loop == 0  # no N: until stopped
        assert p.parse_args([*cmd, "--loop", "3"]).loop == 3


def test_ecu_duration_and_loop_stop_the_emulator(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "auxhil", "ecu", "fig6_4_pump.yaml", "--loop", "--duration", "0.5",
         "-c", f"ecu-{tmp_path.name}"], check=False, capture_output=True, text=True, timeout=60, cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert "ecu stopped (requested)" in out.stderr  # 0.1 s scenario looped until --duration, then stopped


def test_simulate_takes_a_config(tmp_path: Path) -> None:
    cfg = tmp_path / "mine.yaml"
    cfg.write_text("extends: default\ninputs: {electrical_load_w: 1234.0}\n", encoding="utf-8")
    assert main(["simulate", "fig6_4_pump.yaml", "--config", str(cfg), "--out", str(tmp_path / "o"),
                 "--no-plot"]) == 0
    assert (tmp_path / "o" / "signals.csv").is_file()


def test_bench_prints_a_table_never_a_repr() -> None:
    figures = {
        "devices": ["compressor", "alternator", "pump"], "frames": 625, "seconds": 1.0, "frame_budget_us": 1600.0,
        "frame_compute_us": {"median": 50.0, "p99": 90.0, "max": 300.0}, "p99_share_of_budget": 0.05625,
        "frame_compute_hot_us": {"median": 40.0, "p99": 70.0}, "lateness_us": {"mean": 20.0, "max": 80.0},
        "overruns": 0, "skipped": 0, "warm_late": 0, "rss_mb": 80.5,
        "alternator_mil_0_16ms": {"per_frame_us": 400.0, "share_of_budget": 0.25},
    }
    table = format_table(figures)
    assert "{" not in table and "[" not in table
    assert any(ln.startswith("frame compute median / p99 / max ") and ln.endswith(" 50 / 90 / 300 us")
               for ln in table.splitlines())
    assert "alternator mil at 0.16 ms per frame  400.0 us (25.0 % of the budget)" in table


def test_a_missing_extra_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                     capsys: pytest.CaptureFixture[str], shared_reference: Path) -> None:
    # python-can's MF4 writer as it is without asammdf (the test environment has it installed); its
    # module executed with asammdf first, as by an earlier MF4 file, else that would undo the patch
    lazymf4.load_real()
    monkeypatch.setattr(can.io.mf4, "asammdf", None)
    log = shared_reference / "can-logs" / "test_CanMessage.asc"
    assert main(["replay", str(log), "--out", str(tmp_path / "o.mf4")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'auxhil[mf4]'" in err and "Traceback" not in err


def test_scenarios_lists_the_shipped_ones(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "shipped scenarios in " in out and "drive_cycle.yaml" in out and "fig6_4_pump.yaml" in out


def test_a_named_subcommand_builds_its_parser_alone() -> None:
    assert chosen_subcommand(["-v", "--debug", "refrigerant-fit", "--points", "3"]) == "refrigerant_fit"
    assert chosen_subcommand(["run", "--help"]) == "run"
    for argv in ([], ["--help"], ["--version"], ["rnu"], ["-v"]):
        assert chosen_subcommand(argv) is None  # the whole parser: it lists every subcommand
    alone = build_parser("replay")
    assert alone.parse_args(["replay", "x.asc", "-v"]).verbose == 1
    with pytest.raises(SystemExit):
        alone.parse_args(["check"])
    probe = ("import runpy, sys\nsys.argv = ['auxhil', 'check', '--help']\n"
             "try:\n    runpy.run_module('auxhil', run_name='__main__')\nexcept SystemExit:\n    pass\n"
             "sys.stderr.write(','.join(sorted(m for m in sys.modules if m.startswith('auxhil.cli.'))))\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=True)
    assert out.stderr.strip() == "auxhil.cli.check,auxhil.cli.options"  # not the FMU exporter's, nor the others
