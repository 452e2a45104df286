"""Modules bound at import and executed on first use."""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from auxhil.lazyimport import executed, lazy, origin


@pytest.fixture
def package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """A module on sys.path whose execution appends to a list in ``sys``."""
    name = "auxhil_lazy_probe"
    (tmp_path / f"{name}.py").write_text(
        "import sys, time\nsys.auxhil_lazy_runs.append(__name__)\n"
        "time.sleep(sys.auxhil_lazy_sleep_s)\nANSWER = 42\n",
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "auxhil_lazy_runs", [], raising=False)
    monkeypatch.setattr(sys, "auxhil_lazy_sleep_s", 0.0, raising=False)
    yield name
    sys.modules.pop(name, None)


def test_the_module_runs_when_an_attribute_is_first_used(package: str) -> None:
    runs: list[str] = sys.auxhil_lazy_runs  # type: ignore[attr-defined]
    module = lazy(package)
    assert runs == [] and sys.modules[package] is module and not executed(package)
    assert origin(package).endswith(f"{package}.py")  # found without executing it
    assert runs == []
    assert module.ANSWER == 42
    assert runs == [package] and executed(package)
    assert module.ANSWER == 42 and runs == [package]  # once
    assert lazy(package) is module is sys.modules[package]  # an imported module is given back as it is
    import auxhil_lazy_probe  # type: ignore[import-not-found]  # noqa: PLC0415 - what a later import sees

    assert auxhil_lazy_probe is module and runs == [package]


def test_threads_that_first_use_a_module_together_see_it_whole_and_run_it_once(package: str) -> None:
    """The module's code takes 0.2 s; eight threads look an attribute up meanwhile (Python 3.11's
    LazyLoader lets the others see the module half executed: an AttributeError)."""
    sys.auxhil_lazy_sleep_s = 0.2  # type: ignore[attr-defined]
    module = lazy(package)
    start = threading.Barrier(8)
    seen: list[object] = []

    def use() -> None:
        start.wait()
        try:
            seen.append(module.ANSWER)
        except AttributeError as err:
            seen.append(err)

    threads = [threading.Thread(target=use) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert seen == [42] * 8
    assert sys.auxhil_lazy_runs == [package]  # type: ignore[attr-defined]


def test_a_module_that_fails_to_execute_stays_unexecuted_and_fails_again(package: str, tmp_path: Path) -> None:
    (tmp_path / f"{package}.py").write_text("raise RuntimeError('broken on purpose')\n", encoding="utf-8")
    module = lazy(package)
    for _ in range(2):
        with pytest.raises(RuntimeError, match="broken on purpose"):
            _ = module.ANSWER
        assert sys.modules[package] is module and not executed(package)


def test_a_missing_or_dotted_module_is_refused_at_once() -> None:
    with pytest.raises(ModuleNotFoundError):
        lazy("auxhil_no_such_module")
    with pytest.raises(ValueError, match="expected a top-level module name"):
        lazy("os.path")
    assert origin("auxhil_no_such_module") == ""


def test_importing_a_submodule_executes_its_package_first(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """As a package imported normally: the submodule's ``from pkg import X`` finds the package whole."""
    pkg = tmp_path / "auxhil_lazy_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("import sys\nsys.auxhil_lazy_runs.append(__name__)\nANSWER = 42\n",
                                     encoding="utf-8")
    (pkg / "sub.py").write_text(
        "import sys\nfrom auxhil_lazy_pkg import ANSWER\nsys.auxhil_lazy_runs.append(__name__)\n", encoding="utf-8"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "auxhil_lazy_runs", [], raising=False)
    try:
        lazy("auxhil_lazy_pkg")
        assert sys.auxhil_lazy_runs == []  # type: ignore[attr-defined]
        import auxhil_lazy_pkg.sub  # type: ignore[import-not-found]  # noqa: PLC0415 - the import under test

        assert sys.auxhil_lazy_runs == ["auxhil_lazy_pkg", "auxhil_lazy_pkg.sub"]  # type: ignore[attr-defined]
        assert auxhil_lazy_pkg.sub.ANSWER == 42 and executed("auxhil_lazy_pkg")
    finally:
        for name in ("auxhil_lazy_pkg.sub", "auxhil_lazy_pkg"):
            sys.modules.pop(name, None)
