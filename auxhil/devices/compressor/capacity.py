"""The evaporator's enthalpy rise ``dh``: cooling capacity ``ac_cooling_capacity_w = mdot dh``.

The refrigerant leaves the condenser as saturated liquid at the discharge
pressure ``p_r``, expands at constant enthalpy through the valve and leaves
the evaporator as saturated vapour at the suction pressure ``p_l``:

    dh = h_vapour(p_l) - h_liquid(p_r).

With CoolProp (the ``refrigerant`` extra) both enthalpies come from its
equation of state at the configured pressures.  Without it, the fallback is

    dh = r_0 + c_v (T_sat(p_l) - T_0) - c_l (T_sat(p_r) - T_0),    T_sat(p) = B / (A - ln p),

``r_0`` the latent heat at ``T_0 = 0 C``, ``c_v`` the slope of the saturated
vapour's enthalpy at 0 C, ``c_l`` the liquid's mean specific heat from 0 to
60 C (the flash loss of the expansion) and ``A``, ``B`` of the
Clausius-Clapeyron line through the normal boiling point and the 0 C
saturation pressure.  The constants are CoolProp 6.x values (REFPROP-grade
equations of state: R134a Tillner-Roth and Baehr 1994, R1234yf Richter et al.
2011).  Up to 17 bar condensing the fallback is within 6 % of CoolProp
(3.4 % for R134a, 4.3 % for R1234yf at 3 / 17 bar), at 20 bar 6-8 % above it:
the two-point saturation line runs a few kelvin low at condenser pressures.

Importing CoolProp costs about 2.5 s of CPU and 70 MB, more than the rest of
a start-up: its ``dh`` is therefore stored on disk between processes
(:mod:`auxhil.diskcache`), keyed by the fluid, the two pressures (as
``repr``, which round-trips exactly) and the installed CoolProp (found
without importing it: its path and modification time).  A process imports
CoolProp only for a value not stored yet; a store that cannot be read or
written only means CoolProp is asked as before.
"""

from __future__ import annotations

import importlib.util
import math
import os
import sys
from typing import NamedTuple

from auxhil import diskcache
from auxhil.errors import ConfigError

#: the stored CoolProp values' kind in :mod:`auxhil.diskcache`
STORE_KIND = "coolprop-dh"


class LatentHeat(NamedTuple):
    """The fallback constants of one refrigerant (CoolProp 6.x)."""

    #: latent heat at 0 C, J/kg
    r0_j_kg: float
    #: slope of the saturated vapour's enthalpy at 0 C, J/(kg K)
    c_vapour_j_kg_k: float
    #: mean specific heat of the saturated liquid, 0 to 60 C, J/(kg K)
    c_liquid_j_kg_k: float
    #: normal boiling point (at 101.325 kPa), K
    t_nbp_k: float
    #: saturation pressure at 0 C, Pa
    p0_pa: float


#: CoolProp 6.x: PropsSI('H', 'T', 273.15, 'Q', 1 / 0), slopes over -10..10 C (vapour) and 0..60 C
#: (liquid), ('T', 'P', 101325, 'Q', 0), ('P', 'T', 273.15, 'Q', 0)
FALLBACK: dict[str, LatentHeat] = {
    "R134a": LatentHeat(198603.0, 582.7, 1458.4, 247.076, 292803.0),
    "R1234yf": LatentHeat(163483.0, 652.8, 1428.8, 243.692, 315880.0),
}

T0_K = 273.15
P_NBP_PA = 101325.0


def saturation_temperature_k(lh: LatentHeat, p_pa: float) -> float:
    """Clausius-Clapeyron ``T_sat(p) = B / (A - ln p)`` through the normal boiling point and 0 C, K."""
    b = math.log(lh.p0_pa / P_NBP_PA) / (1.0 / lh.t_nbp_k - 1.0 / T0_K)
    a = math.log(lh.p0_pa) + b / T0_K
    return b / (a - math.log(p_pa))


def fallback_enthalpy_rise(name: str, p_l: float, p_r: float) -> float:
    """``dh`` from the latent-heat constants of :data:`FALLBACK`, J/kg."""
    if name not in FALLBACK:
        known = ", ".join(sorted(FALLBACK))
        raise ConfigError([
            f"compressor.refrigerant: expected a refrigerant with fallback constants ({known}) "
            f"or the 'refrigerant' extra (CoolProp) installed, but got {name!r}"
        ])
    lh = FALLBACK[name]
    vapour = lh.c_vapour_j_kg_k * (saturation_temperature_k(lh, p_l) - T0_K)
    return lh.r0_j_kg + vapour - lh.c_liquid_j_kg_k * (saturation_temperature_k(lh, p_r) - T0_K)


def coolprop_enthalpy_rise(name: str, p_l: float, p_r: float) -> float | None:
    """``h_vapour(p_l) - h_liquid(p_r)`` from CoolProp, J/kg; ``None`` without the extra or for an unknown fluid.

    Read from the store when an earlier process asked the same installed CoolProp (module doc).
    """
    installed = _coolprop_install()
    if installed is None:
        return None
    key = f"{name}|{p_l!r}|{p_r!r}|{installed}"
    stored = diskcache.load(STORE_KIND, key)
    if isinstance(stored, float):
        return stored
    dh = _ask_coolprop(name, p_l, p_r)
    if dh is not None:
        diskcache.save(STORE_KIND, key, dh)
    return dh


def _ask_coolprop(name: str, p_l: float, p_r: float) -> float | None:
    try:
        from CoolProp.CoolProp import PropsSI  # noqa: PLC0415  (optional extra)
    except ImportError:
        return None
    try:
        return float(PropsSI("H", "P", p_l, "Q", 1, name) - PropsSI("H", "P", p_r, "Q", 0, name))
    except ValueError:
        return None


def _coolprop_install() -> str | None:
    """Which CoolProp is installed, without importing it: ``"path@mtime"``; None = none importable."""
    if "CoolProp" in sys.modules and sys.modules["CoolProp"] is None:  # made unimportable on purpose
        return None
    try:
        spec = importlib.util.find_spec("CoolProp")
    except (ImportError, ValueError):
        return None
    if spec is None or spec.origin is None:
        return None
    try:
        return f"{spec.origin}@{os.stat(spec.origin).st_mtime_ns}"
    except OSError:
        return None


def enthalpy_rise_j_kg(name: str, p_l: float, p_r: float) -> float:
    """The evaporator's ``dh`` at the configured pressures: CoolProp if installed, else the fallback, J/kg."""
    dh = coolprop_enthalpy_rise(name, p_l, p_r)
    return dh if dh is not None else fallback_enthalpy_rise(name, p_l, p_r)
