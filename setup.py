"""The optional compiled build of the plant's hot modules.

``AUXHIL_MYPYC=1 pip install .`` (or ``-e .``) compiles :data:`COMPILED` with mypyc, mypy's compiler of
typed Python to C extensions: the same source, twice as fast in the hil plant's step, outputs identical to
the bit (``docs/speed.md``).  It needs a C compiler; :mod:`buildsupport.auxhil_build` adds mypy to the
build's requirements.  Without the variable the package is pure Python, as everything else in it is.
"""

import os
import sys

from setuptools import setup

#: the modules of the hil plant's step (its profile: the compressor's kernel and step, the alternator's
#: step, map and regulator, the pump, the plant's own loop); nothing else is worth compiling
COMPILED = [
    "auxhil/devices/compressor/fast.py",
    "auxhil/devices/compressor/leakage.py",
    "auxhil/devices/compressor/model.py",
    "auxhil/devices/alternator/model.py",
    "auxhil/devices/alternator/hilmap.py",
    "auxhil/devices/alternator/regulator.py",
    "auxhil/devices/pump/hil.py",
    "auxhil/devices/pump/circuit.py",
    "auxhil/plant/plant.py",
]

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

setup(ext_modules=ext_modules)
