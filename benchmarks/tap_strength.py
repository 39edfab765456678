#!/usr/bin/env python3
"""The tap's strength against what tapping does to a bed: on the DEM test case (0.4 and 0.75 mm
spheres, the side-periodic cell 6 x 5 apparatus lengths, the apparatus = the case's largest D50,
0.75 mm), a fixed number of taps at each stroke (in apparatus lengths), the plateau rule off, for
the one-size beds and the 1:1 mixture: the poured PF, the PF after the last tap, the plateau of the
fitted compaction law with its standard error (empty where the curve had not begun to level
off), and the segregation (coarse volume fraction in the
top third of the bed minus the bottom third) after the pour and after the last tap.

    python benchmarks/tap_strength.py [--strokes 0.13,0.4,1.33,4,40] [--mixtures 1:0,1:1,0:1]
        [--taps 60] [--seeds 1,2] [--jobs 2] [--work DIR] [--csv FILE] [--dry-run]

What it is for: the lab's stroke (3 mm, ASTM B527) is 40 diameters of the paper's coarse powder;
which stroke the DEM's few-diameter-deep, reduced-modulus bed should get is a choice this table
informs (case/dem_table.py, docs/dem.md "The tap"). Runs are cached under --work.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pandas as pd  # noqa: E402

from packcli.analysis.compaction import fit_compaction  # noqa: E402
from packcli.case.loader import load_case  # noqa: E402
from packcli.dem.cost import forecast, makespan, probe  # noqa: E402
from packcli.dem.profile import Profile  # noqa: E402
from packcli.dem.render import render  # noqa: E402
from packcli.dem.setup import build_setup  # noqa: E402
from tables import print_and_write, run_largest_first  # noqa: E402

TEST_CASE = ROOT / "tests" / "data" / "dem_case"


def numbers(text: str, kind=float) -> list:
    return [kind(x) for x in text.split(",")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strokes", default="0.13,0.4,1.33,4,40", help="strokes in apparatus lengths")
    ap.add_argument("--mixtures", default="1:0,1:1,0:1")
    ap.add_argument("--taps", type=int, default=60)
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--work", default=str(Path(tempfile.gettempdir()) / "packcli-tap-strength"))
    ap.add_argument("--csv")
    ap.add_argument("--dry-run", action="store_true", help="price the runs, run nothing")
    args = ap.parse_args()
    case = load_case(TEST_CASE)
    version = Profile.from_env().version()
    jobs = []
    for stroke in numbers(args.strokes):
        # every tap the same protocol: the plateau rule cannot stop a run (the curves compare tap by tap)
        s = dataclasses.replace(case.dem, container="periodic", apparatus="case", container_diameters=6.0,
                                bed_height_diameters=5.0, taps=args.taps, tap_stroke_diameters=stroke,
                                tap_height_mm=None, plateau_change=1e-7, max_particle_steps=1e13)
        for mix in args.mixtures.split(","):
            for seed in numbers(args.seeds, int):
                setup = build_setup(case, mix, "tap", resolution="quick", seed=seed, settings=s)
                jobs.append((stroke, mix, seed, render(setup, version, model_name="tap-strength")))
    p = probe()
    prices = [forecast(j[3], {}, p) for j in jobs]
    print(f"{len(jobs)} tap runs of {args.taps} taps; forecast on {args.jobs} job(s) "
          f"{makespan([f.wall_s for f in prices], args.jobs) / 60:.1f} min")
    if args.dry_run:
        return
    done = run_largest_first([j[3] for j in jobs], args.work, args.jobs, prices)
    rows = []
    for i, (stroke, mix, seed, _) in enumerate(jobs):
        st = done[i]
        r = st.result if st.ok else {}
        # the law fitted here, not read from result.json: a cached run keeps the fit of the code that ran it
        fit = fit_compaction(r["compaction_taps"], r["compaction_curve"], r["bulk_pf"]) if r else {}
        plateau = bool(fit) and fit["ok"] and not fit["note"]
        rows.append(dict(stroke_diameters=stroke, mixture=mix, seed=seed, particles=r.get("particles"),
                         bulk_pf=r.get("bulk_pf"), last_pf=r.get("tap_pf_last"),
                         plateau_pf=fit["asymptote"] if plateau else None, plateau_se=fit["asymptote_se"] if plateau else None,
                         tau_taps=fit.get("tau"), beta=fit.get("beta"),
                         hausner=r.get("tap_pf_last", float("nan")) / r.get("bulk_pf", float("nan")) if r else None,
                         segregation_poured=r.get("bulk_segregation"), segregation_tapped=r.get("segregation"),
                         wall_s=round(st.wall_time_s, 1), status=st.status if st.ok else f"{st.status}/{st.failure}"))
    df = pd.DataFrame(rows)
    print_and_write(df, args.csv, "{:.4f}", f"test case, side-periodic cell 6 x 5, {args.taps} taps per stroke")
    print("\nmeans over seeds")
    cols = ["bulk_pf", "last_pf", "plateau_pf", "hausner", "segregation_poured", "segregation_tapped", "wall_s"]
    print(df.groupby(["mixture", "stroke_diameters"], sort=False)[cols].mean().round(4).to_string())


if __name__ == "__main__":
    main()
