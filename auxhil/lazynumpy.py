"""numpy bound at import and executed when first used (:func:`auxhil.lazyimport.lazy`).

The start-up of ``auxhil replay`` and ``auxhil run`` uses none of it (docs/speed.md), so the modules on
their path take it from here: ``from auxhil.lazynumpy import np``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from auxhil.lazyimport import lazy

if TYPE_CHECKING:
    import numpy as np
else:
    np = lazy("numpy")

__all__ = ["np"]
