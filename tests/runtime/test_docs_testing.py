"""The example of docs/testing.md runs as a user's test file, with the plugin from its entry point."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from .procs import ROOT, env


def test_the_documented_example_passes_under_pytest(tmp_path: Path) -> None:
    text = (ROOT / "docs" / "testing.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "docs/testing.md lost its example"
    test_file = tmp_path / "test_user_example.py"
    test_file.write_text(blocks[0], encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir", str(tmp_path), str(test_file)],
        cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=120, check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "2 passed" in proc.stdout


def test_fixture_harnesses_are_independent(auxhil_sim_factory) -> None:  # type: ignore[no-untyped-def]
    a = auxhil_sim_factory()
    b = auxhil_sim_factory(overrides={"pump.efficiency": 0.8})
    a.ecu.set(engine_speed_rpm=3000)
    b.ecu.set(engine_speed_rpm=1200)
    a.run_for(0.2)
    b.run_for(0.2)
    assert a.ecu.values["engine_speed_rpm"] == 3000
    assert b.ecu.values["engine_speed_rpm"] == 1200
    assert b.config.raw["pump"]["efficiency"] == 0.8
