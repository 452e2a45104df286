"""Which of the plant's modules this install runs compiled: the optional mypyc build (``setup.py``).

``AUXHIL_MYPYC=1 pip install .`` compiles :data:`MODULES` to C extensions from the same source;
a module then has its extension beside its ``.py``, and Python's import takes the extension first.
``auxhil --version`` and ``auxhil bench`` say which build runs, since the offline figures depend on it.
"""

from __future__ import annotations

import importlib.machinery
from pathlib import Path

#: the modules the compiled build compiles (``setup.py`` reads them from here): those of the hil plant's
#: step by its profile (the compressor's kernel and step, the alternator's step, map and regulator, the
#: pump, the belt, the plant's own loop); nothing else is worth compiling
MODULES = (
    "auxhil.devices.compressor.fast",
    "auxhil.devices.compressor.leakage",
    "auxhil.devices.compressor.model",
    "auxhil.devices.alternator.model",
    "auxhil.devices.alternator.hilmap",
    "auxhil.devices.alternator.regulator",
    "auxhil.devices.pump.hil",
    "auxhil.devices.pump.circuit",
    "auxhil.plant.belt",
    "auxhil.plant.plant",
)

_ROOT = Path(__file__).resolve().parent.parent


def _extension(base: Path) -> Path | None:
    """The C extension of the module whose source is ``base`` + ``.py``, if built."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = base.with_name(base.name + suffix)
        if path.is_file():
            return path
    return None


def compiled_modules(root: Path = _ROOT) -> tuple[str, ...]:
    """The modules of :data:`MODULES` that have a C extension beside their source under ``root`` (the folder
    holding the ``auxhil`` package): none in a pure-Python install."""
    return tuple(name for name in MODULES if _extension(root.joinpath(*name.split("."))) is not None)


def stale_modules(root: Path = _ROOT) -> tuple[str, ...]:
    """The compiled modules whose source changed after their extension was built: Python still imports the
    extension, so the change has no effect until the build runs again."""
    stale = []
    for name in MODULES:
        base = root.joinpath(*name.split("."))
        ext = _extension(base)
        source = base.with_name(base.name + ".py")
        if ext is not None and source.is_file() and source.stat().st_mtime > ext.stat().st_mtime:
            stale.append(name)
    return tuple(stale)


def build_name() -> str:
    """``"pure Python"``, or how many of the plant's modules run compiled (and how many have changed since)."""
    n = len(compiled_modules())
    if n == 0:
        return "pure Python"
    stale = stale_modules()
    rebuild = f"; {len(stale)} changed since, install again to rebuild" if stale else ""
    return f"plant compiled with mypyc: {n} of {len(MODULES)} modules{rebuild}"
