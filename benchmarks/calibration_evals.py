#!/usr/bin/env python3
"""What each evaluation of a ``packcli calibrate`` run did: one row per evaluated parameter value
and run, read from the run folders calibrate left in the case's cache
(``CASE/results/dem/<model>-<effect>-<value>/<resolution>/runs/*/status.json``), with the run's
own within-run error beside its result (a heap's sector scatter as ``repose_sem``), so the
scatter between evaluations can be held against it.

    python benchmarks/calibration_evals.py --case cases/fe-amorphous-bimodal --effect adhesion_eepa \
        [--model baseline] [--resolution quick] [--csv docs/results/paper-calibration-evals.csv]
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import pandas as pd

from tables import print_and_write

# each experiment's observable and the result key of its own within-run error (a heap's sector
# scatter, the tap plateau fit's error; a poured bed's bulk PF records none)
OBSERVABLES = {"repose": ("repose_deg", "repose_sem"), "tap": ("tap_pf", "tap_pf_se"), "fill": ("bulk_pf", None)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", required=True)
    ap.add_argument("--effect", required=True)
    ap.add_argument("--model", default="baseline")
    ap.add_argument("--resolution", default="quick")
    ap.add_argument("--csv")
    args = ap.parse_args()
    folder = re.compile(rf"{re.escape(args.model)}-{re.escape(args.effect)}-([0-9.eE+-]+)")
    rows = []
    for d in sorted((Path(args.case) / "results" / "dem").iterdir()):
        m = folder.fullmatch(d.name)
        if not m:
            continue
        for status in sorted((d / args.resolution / "runs").glob("*/status.json")):
            s = json.loads(status.read_text())
            experiment, mixture = s["run_id"].split("-")[0], ":".join(s["run_id"].split("-")[1:3])
            value, sem = OBSERVABLES[experiment]
            res = s.get("result") or {}
            rows.append(dict(effect=args.effect, value=float(m.group(1)), experiment=experiment, mixture=mixture,
                             observable=value, result=res.get(value), within_run_sem=res.get(sem) if sem else None,
                             status=s["status"], wall_s=round(s.get("wall_time_s") or 0.0)))
    if not rows:
        raise SystemExit(f"no evaluations of {args.effect} on {args.model} under {args.case}/results/dem")
    print_and_write(pd.DataFrame(rows).sort_values(["value", "mixture"]), args.csv)


if __name__ == "__main__":
    main()
