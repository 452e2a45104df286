"""Frame builders for the bus tests (layouts from the DBC via cantools, never literal bytes)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import can

from auxhil.bus.codec import Codec

#: the checkout: the daemons the recording tests start run from it
ROOT = Path(__file__).resolve().parents[2]


def frame(codec: Codec, message: str, t: float = 0.0, **signals: float) -> can.Message:
    """A frame of ``message`` with the given signal values; the others at 0 (clamped into range).

    A message the mapping protects gets its E2E CRC for the counter it carries (its counter signal's value).
    """
    msg = codec.message(message)
    values: dict[str, Any] = {}
    for sig in msg.signals:
        lo = sig.minimum if sig.minimum is not None else 0.0
        hi = sig.maximum if sig.maximum is not None else 0.0
        values[sig.name] = min(max(0.0, lo), hi)
    values.update(signals)
    data = msg.encode(values, scaling=True, strict=False)
    spec = codec.resolved.e2e.get(message)
    if spec is not None:
        data = spec.apply(data, spec.counter_of(data))
    return can.Message(
        timestamp=t, arbitration_id=msg.frame_id, is_extended_id=msg.is_extended_frame, data=data, is_fd=msg.is_fd
    )


def daemon_env() -> dict[str, str]:
    """The environment of a daemon started from the checkout."""
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def record_command(target: Path) -> list[str]:
    """``auxhil run --record target``: the built-in ECU on the virtual bus."""
    return [sys.executable, "-m", "auxhil", "run", "--quiet", "--record", str(target)]


def record_then_kill_9(target: Path, grown: Path, min_bytes: int) -> float:
    """Record to ``target`` until ``grown`` holds more than ``min_bytes`` (its first commit with frames), 3 s
    more, then SIGKILL the daemon; the wall time of the kill."""
    proc = subprocess.Popen(record_command(target), cwd=ROOT, env=daemon_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and (not grown.exists() or grown.stat().st_size <= min_bytes):
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.05)
        time.sleep(3.0)
        killed_at = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()
    return killed_at
