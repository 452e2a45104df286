"""Modules bound at import, executed when first used: what a start-up that does not use them does not pay for.

:func:`lazy` is the standard library's recipe (:class:`importlib.util.LazyLoader`) with a lock: the module
object is made and put in ``sys.modules`` at once, its code runs in it on the first attribute looked up (all
but its ``__spec__``, ``__name__`` and ``__dict__``); another thread looking one up meanwhile waits for it.
(Python 3.11's LazyLoader has no lock: a second thread could see the module half executed and get an
AttributeError.)  It is for third-party libraries that only some paths of a command use, imported at
module level as::

    ldfparser = lazy("ldfparser")  # executed when an LDF is parsed, not at start-up

Until then ``import name`` elsewhere gives the same object unexecuted; ``from name import x`` looks ``x`` up,
and importing a submodule looks ``__path__`` up, so both execute it first; ``find_spec`` and :func:`origin`
read its ``__spec__`` and do not.  A module already imported is given back as it is.
"""

from __future__ import annotations

import importlib.util
import sys
import threading
from types import ModuleType
from typing import Any

_lock = threading.RLock()
#: the names of the modules being executed now (by the thread holding :data:`_lock`)
_running: set[str] = set()


#: what is looked up on a module bound by :func:`lazy` without executing it: its spec (``find_spec``,
#: :func:`origin`) and what executing it reads
_QUIET = frozenset({"__spec__", "__name__", "__dict__", "__class__"})


class Unexecuted(ModuleType):
    """A module bound by :func:`lazy` whose code has not run yet: any other attribute looked up runs it."""

    def __getattribute__(self, attr: str) -> Any:
        if attr not in _QUIET:
            _execute(self)
        return ModuleType.__getattribute__(self, attr)


def _execute(module: ModuleType) -> None:
    """Run ``module``'s code in it, once; other threads wait for it to finish."""
    name = module.__name__
    with _lock:
        if type(module) is not Unexecuted or name in _running:  # done, or its own imports look it up
            return
        spec = module.__spec__
        assert spec is not None and spec.loader is not None
        before = dict(module.__dict__)
        _running.add(name)
        try:
            spec.loader.exec_module(module)
        except BaseException:
            module.__dict__.clear()  # unexecuted again: the next use runs it again (and fails again)
            module.__dict__.update(before)
            raise
        finally:
            _running.discard(name)
        object.__setattr__(module, "__class__", ModuleType)  # executed: looked up as any module from now on


def lazy(name: str) -> ModuleType:
    """The top-level module ``name``, its code executed when one of its attributes is first looked up.

    Raises ModuleNotFoundError at once when it is not installed.
    """
    if "." in name:  # finding a submodule would execute its package
        raise ValueError(f"expected a top-level module name, but got {name!r}")
    with _lock:
        module = sys.modules.get(name)
        if module is not None:
            return module
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        module = importlib.util.module_from_spec(spec)
        module.__class__ = Unexecuted
        sys.modules[name] = module
        return module


def executed(name: str) -> bool:
    """Whether the module ``name`` is imported and its code has run (one bound by :func:`lazy` and unused has not)."""
    module = sys.modules.get(name)
    return module is not None and type(module) is not Unexecuted


def origin(name: str) -> str:
    """Where the installed module ``name`` is read from (its file), found without executing it."""
    spec = importlib.util.find_spec(name)
    return str(spec.origin) if spec is not None else ""
