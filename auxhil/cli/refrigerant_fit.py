"""``auxhil refrigerant-fit NAME``: the thesis's (4.10)-(4.13) fit from CoolProp data.

Prints ``gamma`` and ``C`` of ``p v^gamma = C`` (p in Pa, v in m^3/kg) for a
refrigerant's saturated vapour over the working pressures; ``--json`` prints
``{"gamma": g, "C": c}`` only.  Needs the ``refrigerant`` extra (CoolProp).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys

LOG = logging.getLogger(__name__)


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "refrigerant-fit",
        help="fit gamma and C of p v^gamma = C from CoolProp saturated-vapour data",
        description=(
            "Least-squares fit (thesis (4.10)-(4.13)) of ln p + gamma ln v = ln C on CoolProp's "
            "saturated-vapour specific volume over the working pressures. Needs: pip install 'auxhil[refrigerant]'."
        ),
    )
    p.add_argument("name", help="CoolProp fluid name, e.g. R134a or R1234yf")
    p.add_argument("--pmin-kpa", type=float, default=200.0, help="lowest pressure, kPa (default 200)")
    p.add_argument("--pmax-kpa", type=float, default=2400.0, help="highest pressure, kPa (default 2400)")
    p.add_argument("--points", type=int, default=100, help="number of data points m (default 100, as the thesis)")
    p.add_argument(
        "--spacing", choices=("log", "linear"), default="log", help="point spacing in pressure (default log)"
    )
    p.add_argument("--json", action="store_true", help='print {"gamma": g, "C": c} only')
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from auxhil.refrigerant import THESIS_R134A, fit_constants, max_curve_difference

    fit = fit_constants(args.name, args.pmin_kpa * 1e3, args.pmax_kpa * 1e3, args.points, args.spacing)
    if args.json:
        sys.stdout.write(json.dumps({"gamma": fit.gamma, "C": fit.C}) + "\n")
        return 0
    lines = [
        f"{fit.name}: p v^gamma = C over {fit.pmin_pa / 1e3:g} kPa to {fit.pmax_pa / 1e3:g} kPa "
        f"({fit.points} {args.spacing}-spaced saturated-vapour points, CoolProp)",
        f"  gamma = {fit.gamma:.4f}",
        f"  C     = {fit.C:.0f}   (p in Pa, v in m^3/kg)",
        f"  largest pressure error of the fit over its points: {100 * fit.max_rel_pressure_error:.1f} %",
    ]
    if fit.name.replace("-", "").upper() == "R134A":
        g0, c0 = THESIS_R134A
        dv = max_curve_difference(THESIS_R134A, (fit.gamma, fit.C), fit.pmin_pa, fit.pmax_pa)
        lines.append(
            f"  thesis 4.1.2: gamma = {g0}, C = {c0:.0f}; difference {100 * (fit.gamma / g0 - 1):+.2f} % "
            f"and {100 * (fit.C / c0 - 1):+.2f} %; specific volumes differ by at most {100 * dv:.1f} %"
        )
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
