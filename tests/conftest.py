"""Shared fixtures: every test fails if it leaves a python-can bus open."""

from __future__ import annotations

import weakref
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"


@pytest.fixture(autouse=True)
def no_leaked_bus(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Track every BusABC created during the test; fail if one is not shut down."""
    created: weakref.WeakSet[can.BusABC] = weakref.WeakSet()
    original_init = can.BusABC.__init__

    def tracking_init(self: can.BusABC, *args: object, **kwargs: object) -> None:
        original_init(self, *args, **kwargs)  # type: ignore[arg-type]
        created.add(self)

    monkeypatch.setattr(can.BusABC, "__init__", tracking_init)
    yield
    leaked = [bus for bus in created if not getattr(bus, "_is_shutdown", True)]
    for bus in leaked:
        bus.shutdown()
    if leaked:
        pytest.fail(f"test leaked {len(leaked)} open CAN bus(es): {leaked!r}")


@pytest.fixture
def shared_reference() -> Path:
    """The shared reference folder (thesis, real CAN logs, OEM DBC)."""
    path = SHARED / "reference"
    if not path.is_dir():
        pytest.skip(f"shared reference material not found at {path}")
    return path
