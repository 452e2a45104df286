"""setuptools' build backend with mypy among the build's requirements when ``AUXHIL_MYPYC=1`` asks for the
compiled build (``setup.py``); otherwise setuptools' own, unchanged."""

import os

from setuptools import build_meta as _meta
from setuptools.build_meta import *  # noqa: F403  (the backend's hooks, as setuptools defines them)

#: what compiling needs beside setuptools: mypyc is part of mypy
MYPYC_REQUIRES = ["mypy>=1.10"]


def _compiler() -> list[str]:
    return MYPYC_REQUIRES if os.environ.get("AUXHIL_MYPYC") == "1" else []


def get_requires_for_build_wheel(config_settings: dict[str, object] | None = None) -> list[str]:
    return _meta.get_requires_for_build_wheel(config_settings) + _compiler()


def get_requires_for_build_editable(config_settings: dict[str, object] | None = None) -> list[str]:
    return _meta.get_requires_for_build_editable(config_settings) + _compiler()
