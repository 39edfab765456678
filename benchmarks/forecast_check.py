#!/usr/bin/env python3
"""The cost forecast against the measured wall time: sweeps of a fresh copy of a case (no
history), first priced by the prior alone, then again with other seeds, priced by the first
sweep's runs. Prints one row per run (forecast and measured steps and seconds) and, per pass,
the median ratio measured/forecast, the share of runs within +-30 %, and the sweep's wall time
against its forecast. ``--csv FILE`` writes the rows.

    python benchmarks/forecast_check.py [--case test|paper] [--experiments tap,repose]
        [--mixtures 1:0,1:1] [--resolution quick] [--jobs 2] [--passes 2]

The probe is the machine's cached one (packcli/dem/cost.py); run on an idle machine.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from packcli.case.loader import load_case  # noqa: E402
from packcli.dem.cost import probe  # noqa: E402
from packcli.dem.sweep import run_sweep  # noqa: E402
from tables import print_and_write  # noqa: E402

CASES = {"test": ROOT / "tests" / "data" / "dem_case", "paper": ROOT / "cases" / "fe-amorphous-bimodal"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(CASES), default="test")
    ap.add_argument("--experiments", default="tap,repose")
    ap.add_argument("--mixtures", default=None)
    ap.add_argument("--resolution", default="quick")
    ap.add_argument("--replicates", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--passes", type=int, default=2)
    ap.add_argument("--csv")
    args = ap.parse_args()
    import pandas as pd

    p = probe()
    print(f"probe: {p.particle_steps_per_s:.3g} particle-steps/s, start-up {p.startup_s:.2g} s ({p.measured})")
    rows, sweeps = [], []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "case"
        shutil.copytree(CASES[args.case], folder, ignore=shutil.ignore_patterns("results"))
        case = load_case(folder)
        for i in range(args.passes):
            res = run_sweep(case, args.experiments.split(","), args.mixtures.split(",") if args.mixtures else None,
                            resolution=args.resolution, replicates=args.replicates, jobs=args.jobs,
                            seed_offset=i * args.replicates, timeout_s=7200)
            man = json.loads((res.folder / "manifest.json").read_text())
            sweeps.append(dict(pass_=i + 1, runs=len(man["runs"]), wall_s=man["wall_time_s"],
                               forecast_s=man["forecast_wall_s"]))
            for r in man["runs"]:
                fc = res.forecasts[r["run_id"]]
                rows.append(dict(pass_=i + 1, basis="prior" if fc.basis == "prior" else "history",
                                 experiment=r["experiment"], mixture=r["mixture"], seed=r["seed"], status=r["status"],
                                 particles=r["particles_forecast"], steps_forecast=r["steps_forecast"],
                                 steps=r["steps"], wall_forecast_s=r["wall_time_forecast_s"], wall_s=r["wall_time_s"]))
    df = pd.DataFrame(rows).rename(columns={"pass_": "pass"})
    df["ratio"] = df.wall_s / df.wall_forecast_s
    print_and_write(df, args.csv, "{:.4g}", f"forecast vs measured, {args.case} case, {args.resolution}, "
                                           f"{args.jobs} jobs")
    for s in sweeps:
        d = df[df["pass"] == s["pass_"]]
        within = ((d.ratio > 0.7) & (d.ratio < 1.3)).mean()
        print(f"pass {s['pass_']} ({d.basis.iloc[0]}): {s['runs']} runs, median measured/forecast "
              f"{d.ratio.median():.2f}, {100 * within:.0f} % of runs within +-30 %; sweep {s['wall_s']:.1f} s "
              f"measured, {s['forecast_s']:.1f} s forecast (ratio {s['wall_s'] / s['forecast_s']:.2f})")


if __name__ == "__main__":
    main()
