#!/usr/bin/env python3
"""Resolution study: PF and repose of a few paper-case mixtures at quick / default / fine.

    python benchmarks/resolution_study.py [--mixtures 0:8,1:7] [--resolutions quick,default,fine] [--jobs 2]

Runs go through packcli's sweep (cached under the case's results/), so rerunning only prints.
Prints, per mixture and resolution: particles, bulk and tap PF (mean ± sem over replicates),
Hausner ratio, and wall time of the runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pandas as pd  # noqa: E402

from packcli.case.loader import load_case  # noqa: E402
from packcli.dem.sweep import run_sweep  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(ROOT / "cases" / "fe-amorphous-bimodal"))
    ap.add_argument("--mixtures", default="0:8,1:7")
    ap.add_argument("--resolutions", default="quick,default,fine")
    ap.add_argument("--experiments", default="tap")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    case = load_case(args.case)
    mixes = args.mixtures.split(",")
    rows = []
    for res in args.resolutions.split(","):
        out = run_sweep(case, args.experiments.split(","), mixes, resolution=res, jobs=args.jobs)
        runs = pd.read_csv(out.folder / "runs.csv")
        runs = runs[runs.mixture.isin(mixes)]
        for mix, g in runs.groupby("mixture", sort=False):
            ok = g[g.status == "finished"]

            def ms(col):
                v = ok[col].dropna()
                if v.empty:
                    return "n/a"
                sem = v.std(ddof=1) / len(v) ** 0.5 if len(v) > 1 else float("nan")
                return f"{v.mean():.4f}" + (f" ± {sem:.4f}" if sem == sem else "")

            rows.append((mix, res, int(ok.particles.median()) if len(ok) else 0, f"{len(ok)}/{len(g)}", ms("bulk_pf"),
                         ms("tap_pf"), ms("hausner_ratio"), ms("repose_deg"), f"{g.wall_time_s.sum():.0f}"))
    header = ["mixture", "resolution", "particles", "finished", "bulk PF", "tap PF", "Hausner", "repose deg", "run s"]
    widths = [max(len(h), *(len(str(r[i])) for r in rows)) for i, h in enumerate(header)]
    print("  ".join(h.ljust(w) for h, w in zip(header, widths)))
    for r in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, widths)))


if __name__ == "__main__":
    main()
