#!/usr/bin/env python3
"""What the paper's S powder alone (8:0) packs to in the DEM when its PSD is resolved, poured and
tapped, frictionless and at the case's friction: the measurement behind the README's "S packing
as close to random close packing as the lab's" (issue #13). Table 2 puts the S powder at 72.0 %,
1.3 points under its whole PSD's random close packing (73.3 %); the quick sweeps' S bed, 3 classes
of the D10-D90, taps to 65.3 %, 3 under its classes' 68.2 %.

Each variant is the S powder in a side-periodic cell ``--width`` of its own D50s wide and tall
(``apparatus = "mixture"``: the quick sweeps' cell, 4 L D50s, holds twice the spheres), cached
under ``--work``, the dearest forecast first. A class set is COUNT equal-volume classes of the
cut [q, 1 - q] of the PSD (``psd_quantiles``); 8 classes of D0.5-D99.5 come within 1.1 points
of the whole PSD's RCP (benchmarks/class_sets.py). Prints each run beside the Farr-Groot RCP of
exactly its classes and writes the table as CSV.

    python benchmarks/s_bed_ceiling.py [--variants ...] [--seeds 1] [--jobs 2] [--csv FILE]
        [--effects '{"adhesion_eepa": {"surface_energy": 7.6e-4}}']

``--effects`` adds effects to every variant with friction (what a contact effect the heaps ask
for costs the tapped S bed); the frictionless pours are the hard-sphere check and take none.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from frictionless_check import PAPER_CASE, class_rcp, frictionless  # noqa: E402
from packcli.case.dem_table import MAX_TAPS, STROKE_DIAMETERS  # noqa: E402
from packcli.case.loader import load_case  # noqa: E402
from packcli.dem.cost import forecast, probe  # noqa: E402
from packcli.dem.profile import Profile  # noqa: E402
from packcli.dem.render import render  # noqa: E402
from packcli.dem.setup import build_setup  # noqa: E402
from seed_scatter import parse_effects, with_contact_items, with_effects  # noqa: E402
from tables import chosen_variants, print_and_write, run_largest_first  # noqa: E402

# variant -> (classes, tail mass q, friction: None = the case's contact (0.5, ASSUMED; its rolling
# resistance on), 0 = frictionless without rolling resistance (frictionless_check.py), experiment)
VARIANTS = {
    "3 cls D10-D90 frictionless pour": (3, 0.1, 0.0, "fill"),
    "8 cls D0.5-D99.5 frictionless pour": (8, 0.005, 0.0, "fill"),
    "3 cls D10-D90 tap": (3, 0.1, None, "tap"),
    "8 cls D0.5-D99.5 tap": (8, 0.005, None, "tap"),
    "8 cls D0.5-D99.5 friction 0.2 tap": (8, 0.005, 0.2, "tap"),
    "3 cls D10-D90 friction 0.2 tap": (3, 0.1, 0.2, "tap"),
}


def settings_for(case, classes: int, q: float, friction, width: float):
    s = case.dem
    if friction == 0.0:
        s = frictionless(s, width, width)
    else:
        s = dataclasses.replace(s, container="periodic", container_diameters=width, bed_height_diameters=width)
        if friction is not None:
            s = dataclasses.replace(s, contact=dataclasses.replace(s.contact, friction=friction))
    return dataclasses.replace(s, apparatus="mixture", classes_per_powder=classes, psd_quantiles=(q, 1.0 - q))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=float, default=12.0, help="cell width and bed height in S D50s")
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--variants", default=",".join(VARIANTS), help=f"comma-separated, of: {', '.join(VARIANTS)}")
    ap.add_argument("--work", default=str(Path(tempfile.gettempdir()) / "packcli-s-bed-ceiling"))
    ap.add_argument("--timeout", type=float, default=7200, help="seconds per run")
    ap.add_argument("--effects", default="{}", help="JSON: effect -> its parameters, added to every variant with friction")
    ap.add_argument("--taps", type=int, help="the most taps a tap run makes (default: the quick resolution's); "
                                             "the plateau rule may stop it before")
    ap.add_argument("--contact", action="append", default=[], metavar="KEY=VALUE",
                    help="a [contact] value for every variant with friction, as in a model file (restitution=0.8)")
    ap.add_argument("--stroke-fine-diameters", type=float,
                    help="the tap's stroke in S D50s, as [dem.tap] stroke_fine_diameters (default: the case's, 0.5)")
    ap.add_argument("--csv", help="write the runs here")
    args = ap.parse_args()
    chosen = chosen_variants(ap, args.variants, VARIANTS)
    added = parse_effects(ap, args.effects)
    if args.taps is not None and not 1 <= args.taps <= MAX_TAPS:
        ap.error(f"--taps: must be 1..{MAX_TAPS}")
    stroke = args.stroke_fine_diameters
    if stroke is not None and not STROKE_DIAMETERS[0] <= stroke <= STROKE_DIAMETERS[1]:
        ap.error(f"--stroke-fine-diameters: must be {STROKE_DIAMETERS[0]:g}..{STROKE_DIAMETERS[1]:g}")
    if (added or args.contact) and any(VARIANTS[name][2] == 0.0 for name in chosen):
        ap.error("--effects/--contact: the frictionless pours take none (they are the hard-sphere check)")
    seeds = [int(x) for x in args.seeds.split(",")]
    case = load_case(PAPER_CASE)
    version = Profile.from_env().version()
    jobs = []
    for name in chosen:
        classes, q, friction, experiment = VARIANTS[name]
        s = settings_for(case, classes, q, friction, args.width)
        if friction != 0.0:
            s = with_effects(with_contact_items(ap, s, args.contact, refused=("friction",)), added, ap)
        if args.taps is not None:
            s = dataclasses.replace(s, taps=args.taps)
        if stroke is not None:
            s = dataclasses.replace(s, tap_stroke_fine_diameters=stroke)
        for seed in seeds:
            setup = build_setup(case, "8:0", experiment, resolution="quick", seed=seed, settings=s)
            jobs.append((name, seed, setup, render(setup, version)))
    p = probe()
    done = run_largest_first([j[3] for j in jobs], args.work, args.jobs, [forecast(j[3], {}, p) for j in jobs],
                             timeout_s=args.timeout)
    rows = []
    for (name, seed, setup, _), st in zip(jobs, done):
        r = st.result if st.ok else {}
        pf = r.get("tap_pf", r.get("bulk_pf"))  # a pour's PF where the run did not tap
        rcp = class_rcp(setup)
        rows.append({"variant": name, "effects": json.dumps(added, separators=(",", ":")) if added else "",
                     **({"contact": " ".join(args.contact)} if args.contact else {}),
                     **({"stroke_fine_diameters": stroke} if stroke is not None else {}),
                     "seed": seed, "status": st.failure or st.status,
                     "particles": r.get("particles"), "bulk_pf": r.get("bulk_pf"), "tap_pf": r.get("tap_pf"),
                     "tap_pf_last": r.get("tap_pf_last"), "taps": r.get("taps"),
                     "plateau_reached": r.get("plateau_reached"), "rcp_classes": round(rcp, 5),
                     "minus_rcp_points": None if pf is None else round(100 * (pf - rcp), 2),
                     "wall_time_s": round(st.wall_time_s or 0.0, 1)})
    print_and_write(pd.DataFrame(rows), args.csv, "{:.4f}",
                    f"the S powder (8:0) in a side-periodic cell {args.width:g} S D50s wide; Table 2: 0.7202, "
                    "the whole PSD's RCP 0.7334")


if __name__ == "__main__":
    main()
