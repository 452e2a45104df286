"""Modules bound at import, executed when first used: what a start-up that does not use them does not pay for.

:func:`lazy` is the standard library's recipe (:class:`importlib.util.LazyLoader`): the module object is
made and put in ``sys.modules`` at once, its code runs on the first attribute looked up on it.  It is for
third-party libraries that only some paths of a command use, imported at module level as::

    ldfparser = lazy("ldfparser")  # executed when an LDF is parsed, not at start-up

A module already imported is given back as it is.  ``from X import name`` of a lazy module executes it
(the name is looked up), so a module bound lazily is used through its attribute (``ldfparser.parse_...``).
"""

from __future__ import annotations

import importlib.util
import sys
import threading
from types import ModuleType

_lock = threading.Lock()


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
        if spec is None or spec.loader is None:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        loader = importlib.util.LazyLoader(spec.loader)
        spec.loader = loader
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        loader.exec_module(module)
        return module


def origin(name: str) -> str:
    """Where the installed module ``name`` is read from (its file), found without executing it."""
    spec = importlib.util.find_spec(name)
    return str(spec.origin) if spec is not None else ""
