"""The evaporator's enthalpy rise: CoolProp when installed, the latent-heat fallback without it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from CoolProp.CoolProp import PropsSI

from auxhil.devices.compressor.capacity import (
    FALLBACK,
    STORE_KIND,
    enthalpy_rise_j_kg,
    fallback_enthalpy_rise,
    saturation_temperature_k,
)
from auxhil.errors import ConfigError


@pytest.mark.parametrize("name", sorted(FALLBACK))
@pytest.mark.parametrize(("p_l", "p_r"), [(3.0e5, 1.7e6), (2.5e5, 1.2e6), (3.5e5, 1.5e6)])
def test_fallback_is_within_six_percent_of_coolprop(name: str, p_l: float, p_r: float) -> None:
    exact = PropsSI("H", "P", p_l, "Q", 1, name) - PropsSI("H", "P", p_r, "Q", 0, name)
    np.testing.assert_allclose(enthalpy_rise_j_kg(name, p_l, p_r), exact, rtol=1e-12)
    np.testing.assert_allclose(fallback_enthalpy_rise(name, p_l, p_r), exact, rtol=0.06)


@pytest.mark.parametrize("name", sorted(FALLBACK))
def test_the_saturation_line_passes_through_its_two_points(name: str) -> None:
    lh = FALLBACK[name]
    np.testing.assert_allclose(saturation_temperature_k(lh, 101325.0), lh.t_nbp_k, rtol=1e-12)
    np.testing.assert_allclose(saturation_temperature_k(lh, lh.p0_pa), 273.15, rtol=1e-12)
    # and lands within 3 K of CoolProp at 17 bar, far outside them
    assert abs(saturation_temperature_k(lh, 1.7e6) - PropsSI("T", "P", 1.7e6, "Q", 0, name)) < 3.0


def test_a_refrigerant_without_constants_is_refused_in_one_line() -> None:
    with pytest.raises(ConfigError, match=r"compressor\.refrigerant: expected a refrigerant with fallback"):
        fallback_enthalpy_rise("R744", 3.5e6, 9.0e6)


_CHILD = (
    "import sys\n"
    "from auxhil.devices.compressor.capacity import enthalpy_rise_j_kg\n"
    "dh = enthalpy_rise_j_kg('R134a', 3.0e5, 1.7e6)\n"
    "print('CoolProp' in sys.modules, repr(dh))\n"
)


def _child(cache: Path) -> tuple[bool, float]:
    env = {**os.environ, "AUXHIL_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, check=True)
    imported, value = out.stdout.split()
    return imported == "True", float(value)


def test_coolprop_is_imported_once_then_its_value_comes_from_the_store(tmp_path: Path) -> None:
    exact = PropsSI("H", "P", 3.0e5, "Q", 1, "R134a") - PropsSI("H", "P", 1.7e6, "Q", 0, "R134a")
    first = _child(tmp_path)
    second = _child(tmp_path)
    assert first == (True, exact)  # CoolProp asked, the value stored
    assert second == (False, exact)  # the same value to the last bit, CoolProp never imported
    (stored,) = tmp_path.glob(f"{STORE_KIND}-*.json")
    stored.write_text("{not json", encoding="utf-8")
    assert _child(tmp_path) == (True, exact)  # a damaged store: CoolProp asked again
