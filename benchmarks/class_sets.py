#!/usr/bin/env python3
"""Size classes for a DEM: what each class set costs in random close packing against the whole
PSD (Farr-Groot, particles/rcp.py) and in particle-steps, for every powder of a case. Prints the
cheapest class set at each RCP error (the Pareto front over both rules, the cuts and 1-12
classes), the equal-volume D10-D90 classes the DEM has used beside them, and ``--csv`` writes both.

    python benchmarks/class_sets.py [--case cases/fe-amorphous-bimodal] [--csv docs/results/class-sets.csv]

Cost: particles per unit solid volume / smallest diameter (relative particle-steps of one bed),
divided by that of one class per powder at its D50.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pandas as pd  # noqa: E402

from packcli.case.loader import load_case  # noqa: E402
from packcli.particles.classes import CUTS_HI, CUTS_LO, RULES, class_cost, evaluate  # noqa: E402
from packcli.particles.psd import characteristic_diameter  # noqa: E402
from packcli.particles.rcp import number_grid, rcp_fraction  # noqa: E402
from tables import print_and_write  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(ROOT / "cases" / "fe-amorphous-bimodal"))
    ap.add_argument("--csv")
    args = ap.parse_args()
    case = load_case(args.case)
    rows = []
    for name, powder in case.powders.items():
        full = rcp_fraction(*number_grid(powder.psd))
        one = class_cost([characteristic_diameter(powder.psd, powder.fit)], [1.0])
        sets = [evaluate(powder.psd, k, lo, hi, rule, full) for rule in RULES for lo in CUTS_LO for hi in CUTS_HI
                for k in range(1, 13)]
        sets.sort(key=lambda c: c.cost)
        best = 1.0
        for c in sets:  # the Pareto front: each cheaper set that is at least 0.001 closer
            if c.rcp_error < best - 0.001:
                best = c.rcp_error
                rows.append(dict(powder=name, kind="pareto", rule=c.rule, k=c.k, lo=c.lo, hi=c.hi, rcp=c.rcp,
                                 rcp_psd=full, rcp_error=c.rcp_error, relative_cost=c.cost / one,
                                 d_min_um=min(c.diameters_um), d_max_um=max(c.diameters_um)))
        for k in (1, 2, 3, 4, 6, 8, 12):  # what the DEM used: equal volume, D10-D90
            c = evaluate(powder.psd, k, 0.1, 0.9, "volume", full)
            rows.append(dict(powder=name, kind="d10-d90 volume", rule=c.rule, k=c.k, lo=0.1, hi=0.9, rcp=c.rcp,
                             rcp_psd=full, rcp_error=c.rcp_error, relative_cost=c.cost / one,
                             d_min_um=min(c.diameters_um), d_max_um=max(c.diameters_um)))
    print_and_write(pd.DataFrame(rows), args.csv)


if __name__ == "__main__":
    main()
