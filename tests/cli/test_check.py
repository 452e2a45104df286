"""``auxhil check``: ok for the shipped file, every problem listed for a bad one."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from auxhil.config import DEFAULT_CONFIG


def _check(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "auxhil", "check", *args], capture_output=True, text=True,
                          check=False)


def test_default_file_is_ok() -> None:
    proc = _check(str(DEFAULT_CONFIG))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().endswith("ok")


def test_bad_file_lists_every_problem(tmp_path: Path) -> None:
    text = DEFAULT_CONFIG.read_text()
    text = text.replace("mode: speed", "mode: chain").replace("frame_s: 0.0016", "frame_s: fast")
    p = tmp_path / "bad.yaml"
    p.write_text(text + "\nextra_section: {}\n")
    proc = _check(str(p))
    assert proc.returncode == 1
    for needle in ("belt.mode", "runtime.frame_s", "extra_section"):
        assert needle in proc.stderr
