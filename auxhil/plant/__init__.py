"""The device-agnostic plant: the model seam (``base``), the belt, and the plant that steps them.

Registers the ``belt`` parameter section.  Devices register themselves with
:func:`auxhil.plant.plant.register_device`; this package imports none.
"""

from auxhil.config import register_section
from auxhil.plant.beltparams import BeltParams

register_section("belt", BeltParams)
