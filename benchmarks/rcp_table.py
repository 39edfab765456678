#!/usr/bin/env python3
"""The geometric ceiling of the paper case: Farr-Groot random close packing of every mixture's
PSD (whole, cut to D10-D90, the DEM's class sets) beside the measured tapped PF (Table 2), and the
time the nine mixtures take (median of 5). Prints a table; ``--csv FILE`` also writes it.

    python benchmarks/rcp_table.py [--csv docs/results/rcp-gap.csv]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


from packcli.case.loader import load_case  # noqa: E402
from packcli.models.registry import parse_model  # noqa: E402
from tables import print_and_write  # noqa: E402

SPECS = ("rcp", "rcp:cut=10/90", "rcp:classes=quick", "rcp:classes=default", "rcp:classes=fine", "rcp:classes=4")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(ROOT / "cases" / "fe-amorphous-bimodal"))
    ap.add_argument("--csv", help="also write the table here")
    args = ap.parse_args()
    case = load_case(args.case)
    m = case.measurements
    table = m[m.observable == "tap_pf"].set_index("mixture")[["value"]].rename(columns={"value": "measured_tap_pf"})
    times = {}
    for spec in SPECS:
        model = parse_model(spec)
        runs = []
        for _ in range(5):
            t = time.perf_counter()
            pred = model.predict(case)
            runs.append(time.perf_counter() - t)
        times[spec] = statistics.median(runs)
        table[spec] = pred.set_index("mixture").value
    table["gap_to_rcp_points"] = 100 * (table["rcp"] - table["measured_tap_pf"])
    print_and_write(table.reset_index(), args.csv, "{:.4f}")
    print("\nwall time of the nine mixtures (median of 5):")
    for spec, t in times.items():
        print(f"  {spec:<22} {t:.3f} s")


if __name__ == "__main__":
    main()
