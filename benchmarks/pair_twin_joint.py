#!/usr/bin/env python3
"""Can the joint calibration find two hidden effects, and what does it need? The pair twin of
tests/test_independent_twins.py (truth: cohesion 2e4 J/m3 and rolling resistance 0.3 in the
candidates' own forms, heaps on the twins' 24-diameter plate) synthesised with REPLICATES truth
runs per point (seed 5), then cohesion and rolling resistance calibrated together (packcli
calibrate's joint fit, each evaluation REPLICATES runs per point) on each set of calibration
observables given. Per set: the fitted strengths with their errors and correlation, how far each
is from the truth's, and the evaluations spent. With --grid C:R,... instead, no fit: chi^2 of
each set at those strengths (cohesion J/m3 : rolling), the landscape the fit walks. The truth's
and the evaluations' runs are cached under --work (the case's results folder): a rerun prints.

--measured names what synth makes (by default the tap and bulk PFs, the heaps' angles and flows):
its noise is drawn in order, so another set is another draw of the noise on the same truth runs.

    python benchmarks/pair_twin_joint.py [--replicates 4] [--on bulk_pf,repose_deg --on
        bulk_pf,repose_deg,flow_coefficient] [--max-evals 10] [--grid 2e4:0.3,1e4:0.45]
        [--measured tap_pf,bulk_pf,repose_deg] [--jobs 2] [--work DIR] [--csv FILE]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from packcli.case.loader import load_case  # noqa: E402
from packcli.dem.models import load_model  # noqa: E402
from packcli.effects import EFFECTS  # noqa: E402
from packcli.loop.calibrate import calibrate, chi2_of  # noqa: E402
from packcli.loop.predict import plan_of, predict  # noqa: E402
from packcli.workflows import run_synth  # noqa: E402
from pair_twin_draws import twin_case  # noqa: E402
from tables import print_and_write  # noqa: E402

TRUTH = {"cohesion": 2e4, "rolling_resistance": 0.3}  # pair_twin_draws.TRUTH's strengths
MEASURED = ("tap_pf", "bulk_pf", "repose_deg", "flow_coefficient")


def landscape(case, grid, sets, replicates, jobs):
    """chi^2 (weighted by the measurements' sigmas, as calibrate's objective) of each set of
    observables at each (cohesion, rolling) of ``grid``, the model's runs at those strengths."""
    meas = case.measurements
    points = [(r.mixture, r.observable, r.value, r.uncertainty) for r in meas.itertuples()]
    base = load_model(case, "baseline")
    rows = []
    for c, r in grid:
        s = base.settings
        for eff, x in (("cohesion", c), ("rolling_resistance", r)):
            e = EFFECTS[eff]
            s = e.apply(s, e.validate({e.parameters[0].name: x}))
        pred, _ = predict(case, s, f"baseline+cohesion={c:g}+rolling_resistance={r:g}", plan_of(meas),
                          resolution="quick", jobs=jobs, replicates=replicates)
        for on in sets:
            sel = [p for p in points if p[1] in on.split(",")]
            chi2, n = chi2_of(sel, pred)
            rows.append({"cohesion": c, "rolling_resistance": r, "on": on, "points": n, "chi2": chi2})
    return pd.DataFrame(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replicates", type=int, default=4)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--on", action="append", help="calibration observables, comma-separated (repeatable)")
    ap.add_argument("--max-evals", type=int, default=10)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--work", default=str(Path(tempfile.gettempdir()) / "packcli-pair-twin-joint"))
    ap.add_argument("--measured", default=",".join(MEASURED), help="what synth makes, comma-separated")
    ap.add_argument("--grid", help="C:R,...: chi^2 at these strengths instead of a fit")
    ap.add_argument("--csv", help="write the table here")
    args = ap.parse_args()
    try:
        grid = [tuple(float(x) for x in g.split(":")) for g in args.grid.split(",")] if args.grid else []
    except ValueError:
        ap.error(f"--grid {args.grid!r}: cohesion:rolling pairs, comma-separated")
    if any(len(g) != 2 for g in grid):
        ap.error(f"--grid {args.grid!r}: cohesion:rolling pairs, comma-separated")
    measured = args.measured.split(",")
    if not set(measured) <= set(MEASURED):
        ap.error(f"--measured {args.measured}: of {', '.join(MEASURED)}")
    sets = args.on or ["bulk_pf,repose_deg", "bulk_pf,repose_deg,flow_coefficient"]
    for s in sets:
        unknown = [o for o in s.split(",") if o not in measured]
        if unknown:
            ap.error(f"--on {s}: not synthesised here: {', '.join(unknown)} (of {', '.join(measured)})")
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    case_dir = twin_case(work)
    tag = "" if measured == list(MEASURED) else "_" + "-".join(measured)
    data = case_dir / f"synth_pair_s{args.seed}_r{args.replicates}{tag}.csv"
    if not data.exists():
        run_synth(case_dir, "truth_pair", data, seed=args.seed, observables=measured, mixtures=["1:0", "1:1", "0:1"],
                  repose_mixtures=["1:0", "0:1"], jobs=args.jobs, replicates=args.replicates)
    case = load_case(case_dir, [data])
    if grid:
        print_and_write(landscape(case, grid, sets, args.replicates, args.jobs), args.csv, "{:.4g}",
                        f"the pair twin's chi^2 at given strengths, {args.replicates} runs per point")
        return
    rows = []
    for s in sets:
        c = calibrate(case, "baseline", list(TRUTH), s.split(","), jobs=args.jobs, replicates=args.replicates,
                      max_evals=args.max_evals)
        row = {"on": s, "replicates": args.replicates, "evaluations": len(c.evaluations)}
        for f in c.fitted:
            row[f.effect] = f.value
            row[f"{f.effect}_sigma"] = f.sigma
            row[f"{f.effect}_off"] = f.value / TRUTH[f.effect] - 1
        row["correlation"] = c.correlation[0][1] if c.correlation else float("nan")
        row["z_rms_calibration"] = c.z_rmse["calibration"]["after"]
        row["z_rms_validation"] = c.z_rmse["validation"]["after"]
        rows.append(row)
        for m in c.messages:
            print(f"  {s}: {m}")
    print_and_write(pd.DataFrame(rows), args.csv, "{:.4g}",
                    f"the pair twin (truth cohesion 2e4 J/m3 + rolling 0.3), {args.replicates} runs per point, "
                    "calibrated jointly")


if __name__ == "__main__":
    main()
