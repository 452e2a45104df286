"""The optional compiled build of the plant's hot modules.

``AUXHIL_MYPYC=1 pip install .`` (or ``-e .``) compiles :data:`COMPILED` (``auxhil.compiled.MODULES``)
with mypyc, mypy's compiler of typed Python to C extensions: the same source, twice as fast in the hil
plant's step, outputs identical to the bit (``docs/speed.md``).  It needs a C compiler;
:mod:`buildsupport.auxhil_build` adds mypy to the build's requirements.  Without the variable the
package is pure Python, as everything else in it is.
"""

import importlib.util
import os
import sys
from pathlib import Path

from setuptools import setup


def _compiled() -> list[str]:
    """The sources of ``auxhil.compiled.MODULES``, read from that module alone (it imports only the
    standard library; the package's own ``__init__`` needs its dependencies)."""
    path = Path(__file__).resolve().parent / "auxhil" / "compiled.py"
    spec = importlib.util.spec_from_file_location("_auxhil_compiled", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return [name.replace(".", "/") + ".py" for name in module.MODULES]


#: the sources mypyc compiles, relative to this folder
COMPILED = _compiled()

ext_modules = []
if os.environ.get("AUXHIL_MYPYC") == "1":
    try:
        from mypyc.build import mypycify
    except ImportError:
        # asking for the build's requirements (egg_info) comes before they are installed
        if "egg_info" not in sys.argv:
            sys.exit("AUXHIL_MYPYC=1: expected mypy (mypyc) in the build environment, but it is not installed")
    else:
        # the build environment has none of the dependencies (numpy, python-can ...): they type as Any,
        # and only the compiled modules' own errors count (the project's mypy gate checks the rest)
        ext_modules = mypycify(["--ignore-missing-imports", "--follow-imports=silent", *COMPILED], opt_level="3",
                               group_name="auxhil_compiled")

if __name__ == "__main__":  # as setuptools runs this file; a test reads COMPILED alone
    setup(ext_modules=ext_modules)
