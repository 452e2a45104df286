"""Modules bound at import and executed on first use."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from auxhil.lazyimport import lazy, origin


@pytest.fixture
def package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """A module on sys.path whose execution appends to a list in ``sys``."""
    name = "auxhil_lazy_probe"
    (tmp_path / f"{name}.py").write_text(
        "import sys\nsys.auxhil_lazy_runs.append(__name__)\nANSWER = 42\n", encoding="utf-8"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "auxhil_lazy_runs", [], raising=False)
    yield name
    sys.modules.pop(name, None)


def test_the_module_runs_when_an_attribute_is_first_used(package: str) -> None:
    runs: list[str] = sys.auxhil_lazy_runs  # type: ignore[attr-defined]
    module = lazy(package)
    assert runs == [] and sys.modules[package] is module
    assert module.ANSWER == 42
    assert runs == [package]
    assert module.ANSWER == 42 and runs == [package]  # once
    assert lazy(package) is module  # an imported module is given back as it is
    assert origin(package).endswith(f"{package}.py")


def test_a_missing_or_dotted_module_is_refused_at_once() -> None:
    with pytest.raises(ModuleNotFoundError):
        lazy("auxhil_no_such_module")
    with pytest.raises(ValueError, match="expected a top-level module name"):
        lazy("os.path")
    assert origin("auxhil_no_such_module") == ""
