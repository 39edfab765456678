#!/usr/bin/env python3
"""What each evaluation of a ``packcli calibrate`` run did: one row per evaluated parameter value
and run, read from the run folders calibrate left in the case's cache
(``CASE/results/dem/<model>-<effect>-<value>/<resolution>/runs/*/status.json``), with the run's
own within-run error beside its result (a heap's sector scatter as ``repose_sem``), so the
scatter between evaluations can be held against it.

    python benchmarks/calibration_evals.py --case cases/fe-amorphous-bimodal --effect adhesion_eepa \
        [--model baseline] [--resolution quick] [--also MODEL ...] [--csv docs/results/paper-calibration-evals.csv]

--also MODEL: the runs of a model file swept by hand beside the calibration (the base model with
the effect at one more value, CASE/models/MODEL.toml), its value read from that file; its rows
say so in ``source``.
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
    ap.add_argument("--also", action="append", default=[], metavar="MODEL",
                    help="a model file swept by hand: the base model with the effect at another value")
    ap.add_argument("--csv")
    args = ap.parse_args()
    folder = re.compile(rf"{re.escape(args.model)}-{re.escape(args.effect)}-([0-9.eE+-]+)")
    sources = []  # (run folder, the effect's value, where the runs came from)
    for d in sorted((Path(args.case) / "results" / "dem").iterdir()):
        if m := folder.fullmatch(d.name):
            sources.append((d, float(m.group(1)), "calibrate"))
    if args.also:
        from packcli.case.loader import load_case
        from packcli.dem.models import load_model
        from packcli.dem.sweep import sweep_dir

        case = load_case(args.case)
        base = load_model(case, args.model)
        for name in args.also:
            extra = load_model(case, name)
            added = {k: v for k, v in extra.effects.items() if k not in base.effects}
            if set(added) != {args.effect} or {k: extra.effects[k] for k in base.effects} != base.effects:
                raise SystemExit(f"{name} is not {args.model} with {args.effect} added (effects: {extra.effects})")
            (value,) = added[args.effect].values()
            sources.append((sweep_dir(case, name, args.resolution).parent, float(value), f"model {name}"))
    rows = []
    for d, effect_value, source in sources:
        for status in sorted((d / args.resolution / "runs").glob("*/status.json")):
            s = json.loads(status.read_text())
            parts = s["run_id"].split("-")  # <experiment>-<a>-<b>-s<seed>-<hash>
            experiment, mixture, seed = parts[0], ":".join(parts[1:3]), int(parts[3][1:])
            value, sem = OBSERVABLES[experiment]
            res = s.get("result") or {}
            rows.append(dict(effect=args.effect, value=effect_value, experiment=experiment, mixture=mixture,
                             seed=seed, observable=value, result=res.get(value),
                             within_run_sem=res.get(sem) if sem else None, status=s["status"],
                             wall_s=round(s.get("wall_time_s") or 0.0), source=source))
    if not rows:
        raise SystemExit(f"no evaluations of {args.effect} on {args.model} under {args.case}/results/dem")
    print_and_write(pd.DataFrame(rows).sort_values(["value", "mixture", "seed"]), args.csv)


if __name__ == "__main__":
    main()
