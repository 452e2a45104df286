"""What ``auxhil run``, ``replay`` and ``simulate`` import at start: nothing they do not use.

Each command runs twice as its own process with an empty store (``AUXHIL_CACHE_DIR``): the first fills
it (the LDF's parse tree, the compressor's enthalpy rise), the second is every later start-up.  Modules
bound lazily (``auxhil.lazyimport``) and never used count as not imported.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import can
import pytest

WRAPPER = textwrap.dedent("""
    import runpy, sys
    sys.argv = ["auxhil"] + sys.argv[1:]
    code = 0
    try:
        runpy.run_module("auxhil", run_name="__main__")
    except SystemExit as end:
        code = end.code
    finally:
        ran = sorted({m.split(".")[0] for m, v in list(sys.modules.items())
                      if v is not None and type(v).__name__ != "Unexecuted"})
        sys.stderr.write("IMPORTED=" + ",".join(ran) + "\\n")
    sys.exit(code)
""")

#: what no start-up of these commands needs: the control server, the plot, the extras, the LDF parser
NEVER = {"starlette", "uvicorn", "httptools", "httpx", "websockets", "jinja2", "lark", "ldfparser", "matplotlib",
         "pandas", "scipy", "asammdf", "CoolProp", "distributed", "pyarrow", "fmpy", "pythonfmu"}


def _imported(argv: list[str], cwd: Path, cache: Path) -> set[str]:
    env = {**os.environ, "AUXHIL_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, "-c", WRAPPER, *argv], capture_output=True, text=True, cwd=cwd,
                         env=env, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    line = next((ln for ln in out.stderr.splitlines() if ln.startswith("IMPORTED=")), None)
    assert line is not None, out.stderr
    return set(line[len("IMPORTED="):].split(","))


@pytest.fixture
def jobs(tmp_path: Path) -> dict[str, list[str]]:
    scenario = tmp_path / "one.yaml"
    scenario.write_text("duration_s: 0.0016\ninputs:\n  engine_speed_rpm: 800\n", encoding="utf-8")
    log = tmp_path / "two.blf"
    with can.Logger(str(log)) as w:
        for i in range(2):
            w.on_message_received(can.Message(arbitration_id=0x7FF, data=bytes(8), timestamp=i * 0.01))
    return {
        "simulate": ["simulate", str(scenario), "--out", str(tmp_path / "sim"), "--no-plot"],
        "replay": ["replay", str(log), "--csv", str(tmp_path / "rep")],
        "run": ["run", "--duration", "0.05", "--quiet", "-c", f"startup-{os.getpid()}"],
    }


@pytest.mark.parametrize("command", ["simulate", "replay", "run"])
def test_a_start_up_imports_only_what_the_command_uses(command: str, jobs: dict[str, list[str]],
                                                       tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    _imported(jobs[command], tmp_path, cache)  # fills the store
    imported = _imported(jobs[command], tmp_path, cache)
    assert imported & NEVER == set()
    assert {"auxhil", "logging"} <= imported  # the walk sees the modules
    if command == "simulate":  # no bus; its table of rows is numpy's; its 50-byte scenario is parsed, not stored
        assert imported & {"can", "cantools", "multiprocessing"} == set()
        assert {"numpy", "yaml"} <= imported
    else:  # the plant's tables are stored, its states plain floats, the replay's CSV written by hand
        assert "can" in imported
        assert "numpy" not in imported
        assert "yaml" not in imported  # the parameter file's (and the ECU's scenario's) data are stored
        assert "multiprocessing" not in imported  # replay's worker processes (``--jobs``) only when taken


BUILD = textwrap.dedent("""
    import pickle, sys
    import auxhil.runtime.isolated
    from auxhil.config import load_config
    from auxhil.plant.plant import build_plant
    cfg = load_config().with_overrides({"alternator.stator_resistance_ohm": 0.031,
                                        "compressor.torque_table_points": 17, "pump.vane_mass_kg": 0.0061})
    sys.stdout.buffer.write(pickle.dumps((cfg, build_plant(cfg, "hil"))))
""")

LOAD = textwrap.dedent("""
    import pickle, sys
    import auxhil.runtime.isolated
    config, plant = pickle.loads(sys.stdin.buffer.read())
    plant.step({"engine_speed_rpm": 900.0})
    sys.stdout.write(type(sys.modules.get("numpy")).__name__)
""")


def test_a_plant_a_reload_built_and_computed_takes_no_numpy_in_the_daemon(tmp_path: Path) -> None:
    """A reload's child computes the tables of new parameters with numpy; what it hands the daemon is plain
    Python, so that the daemon's frame never pays numpy's first import."""
    env = {**os.environ, "AUXHIL_CACHE_DIR": str(tmp_path / "empty")}
    built = subprocess.run([sys.executable, "-c", BUILD], capture_output=True, env=env, timeout=120, check=True)
    loaded = subprocess.run([sys.executable, "-c", LOAD], input=built.stdout, capture_output=True, env=env,
                            timeout=120, check=True)
    assert loaded.stdout.decode() == "Unexecuted"  # bound, never executed
