#!/usr/bin/env python3
"""Is a heap big enough to show its angle? For a case and a set of effects, pours the heaps of
--mixtures on plates of several diameters (in apparatus lengths: [dem.repose] plate_diameters;
the powder poured scales with the plate's cube) and prints, per plate, each heap's mean angle and
SD over SEEDS seeds, the rms of the runs' own errors and the median wall time (seed_scatter.py's
table). A heap too small for its angle lies flatter than a larger one and scatters more; the
smallest plate whose mean agrees with the next larger one's is the size to test with.

    python benchmarks/heap_size.py --case tests/data/dem_case \\
        --effects '{"cohesion": {"cohesion_energy_density": 2e4}, "rolling_resistance": {"coefficient": 0.3}}' \\
        [--plates 16,24,32] [--mixtures 1:0,0:1] [--seeds 6] [--jobs 2] [--csv FILE]
        [--repose plate_friction=0.9 --repose plate_rolling_friction=0.9]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from packcli.case.dem_table import REPOSE_KEYS  # noqa: E402
from packcli.case.loader import load_case  # noqa: E402
from seed_scatter import scatter, with_effects  # noqa: E402
from tables import print_and_write  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(ROOT / "tests" / "data" / "dem_case"))
    ap.add_argument("--effects", default="{}", help="JSON: effect -> its parameters, added to the case's [dem]")
    ap.add_argument("--plates", default="16,24,32", help="plate diameters, in apparatus lengths")
    ap.add_argument("--mixtures", default="1:0,0:1")
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--resolution", default="quick")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--work", default=str(Path(tempfile.gettempdir()) / "packcli-heap-size"))
    ap.add_argument("--repose", action="append", default=[], metavar="KEY=VALUE",
                    help="another [dem.repose] number for every plate (plate_friction=0.9, ...)")
    ap.add_argument("--csv", help="write the summary here")
    args = ap.parse_args()
    case = load_case(args.case)
    settings = with_effects(case.dem, args.effects)
    extra = {}
    for item in args.repose:
        k, _, v = item.partition("=")
        try:
            extra[k] = float(v)
        except ValueError:
            ap.error(f"--repose {item!r}: KEY=NUMBER")
    unknown = sorted(set(extra) - set(REPOSE_KEYS))
    if unknown:
        ap.error(f"not a [dem.repose] key: {', '.join(unknown)} (one of {', '.join(REPOSE_KEYS)})")
    for k, x in extra.items():  # the ranges a case file's [dem.repose] is held to
        lo, hi = REPOSE_KEYS[k]
        if not lo <= x <= hi:
            ap.error(f"--repose {k}={x:g} is outside {lo:g}..{hi:g}")
    settings = dataclasses.replace(settings, repose={**settings.repose, **extra})
    tables = []
    for plate in (float(x) for x in args.plates.split(",")):
        s = dataclasses.replace(settings, repose={**settings.repose, "plate_diameters": plate})
        _, summary = scatter(case, s, ["repose"], args.mixtures.split(","), args.seeds, resolution=args.resolution,
                             jobs=args.jobs, work=args.work)
        tables.append(summary.assign(plate_diameters=plate))
    out = pd.concat(tables, ignore_index=True)
    out = out[["plate_diameters"] + [c for c in out.columns if c != "plate_diameters"]]
    print_and_write(out, args.csv, "{:.4f}", f"heaps by plate size (effects {args.effects}; [dem.repose] {extra})")


if __name__ == "__main__":
    main()
