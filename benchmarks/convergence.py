#!/usr/bin/env python3
"""Convergence of the paper case's poured packing in the side-periodic cell: the bulk and core
packing fraction of a fill against the cell width (in the case's apparatus length, its largest
D50) with one class per powder, and against the number of size classes per powder at one width.
Per mixture the bulk PF is fitted as PF(w) = PF_inf + a / w, and the table says from which width
every wider cell is within 0.5 point of the widest; against the classes, PF = PF_psd - s * cost
(cost: what the classes lose in random close packing against the whole PSD, particles/rcp.py),
and the table says from which class count the shortfall s * cost is under 0.5 point.

    python benchmarks/convergence.py [--mixtures 8:0,5:3,0:8] [--widths 4,6,8,10] [--classes 1,2,3,5]
        [--height 5] [--seeds 1,2] [--jobs 1] [--work DIR] [--csv FILE] [--dry-run]

Runs are cached under --work (default: a folder in the system's temp dir), so a rerun prints.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from packcli.case.loader import load_case  # noqa: E402
from packcli.dem.cost import forecast, makespan, probe  # noqa: E402
from packcli.dem.profile import Profile  # noqa: E402
from packcli.dem.render import render  # noqa: E402
from packcli.dem.setup import build_setup  # noqa: E402
from tables import print_and_write, run_largest_first  # noqa: E402

PAPER_CASE = ROOT / "cases" / "fe-amorphous-bimodal"
TOLERANCE = 0.005  # half a point of packing fraction


def ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",")]


def fit_width(g: pd.DataFrame, col: str):
    """PF_inf, a of PF = PF_inf + a / w over the mean PF per width; the smallest width from which
    every wider cell's mean PF is within TOLERANCE of the widest cell's."""
    m = g.groupby("width")[col].mean().dropna()
    if len(m) < 2:
        return None
    a, pf_inf = np.polyfit(1.0 / m.index.to_numpy(float), m.to_numpy(), 1)
    widest = m.iloc[-1]
    ok = [w for w in m.index if (abs(m[m.index >= w] - widest) <= TOLERANCE).all()]
    return pf_inf, a, min(ok)


def fit_classes(g: pd.DataFrame, col: str):
    """PF_psd, s of PF = PF_psd - s * cost (cost: what the classes lose in RCP against the whole
    PSD, so PF_psd is the bed the whole PSD would give); the smallest class count whose shortfall
    s * cost is within TOLERANCE, or None."""
    m = g.groupby("classes").agg(pf=(col, "mean"), cost=("class_cost", "first")).dropna()
    if len(m) < 2:
        return None
    slope, pf_psd = np.polyfit(m.cost.to_numpy(), m.pf.to_numpy(), 1)
    ok = [k for k, c in zip(m.index, m.cost) if -slope * c <= TOLERANCE]
    return pf_psd, -slope, min(ok) if ok else None


def grid(widths, classes, class_width: int):
    """(width, classes) points: every width with one class per powder and every class count at
    ``class_width`` (a cross, ~4x cheaper than the full grid), or with ``class_width`` 0 the full grid."""
    if not class_width:
        return [(w, k) for w in widths for k in classes]
    return list(dict.fromkeys([(w, 1) for w in widths] + [(class_width, k) for k in classes]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mixtures", default="8:0,5:3,0:8")
    ap.add_argument("--widths", default="4,6,8,10")
    ap.add_argument("--classes", default="1,2,3,5")
    ap.add_argument("--class-width", type=int, default=6,
                    help="the width of the class series (the width series has one class per powder); 0: the "
                         "full grid of widths x classes")
    ap.add_argument("--height", type=float, default=5.0, help="bed height in apparatus lengths")
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--work", default=str(Path(tempfile.gettempdir()) / "packcli-convergence"))
    ap.add_argument("--csv")
    ap.add_argument("--dry-run", action="store_true", help="price the grid, run nothing")
    args = ap.parse_args()
    case = load_case(PAPER_CASE)
    version = Profile.from_env().version()
    jobs = []
    for mix in args.mixtures.split(","):
        for w, k in grid(ints(args.widths), ints(args.classes), args.class_width):
            s = dataclasses.replace(case.dem, container="periodic", container_diameters=float(w),
                                    bed_height_diameters=args.height, classes_per_powder=k,
                                    max_particles=10**6, max_particle_steps=1e13)
            for seed in ints(args.seeds):
                setup = build_setup(case, mix, "fill", resolution="quick", seed=seed, settings=s)
                jobs.append((mix, w, k, seed, setup, render(setup, version, model_name="convergence")))
    p = probe()
    prices = [forecast(j[5], {}, p) for j in jobs]
    print(f"{len(jobs)} fill runs, {sum(f.particles for f in prices):,} particles in all; forecast on {args.jobs} "
          f"job(s) {makespan([f.wall_s for f in prices], args.jobs) / 60:.1f} min (largest run "
          f"{max(f.particles for f in prices):,} particles, {max(f.wall_s for f in prices) / 60:.1f} min)")
    if args.dry_run:
        return
    done = run_largest_first([j[5] for j in jobs], args.work, args.jobs, prices)
    rows = []
    for i, (mix, w, k, seed, setup, _) in enumerate(jobs):
        st = done[i]
        r = st.result if st.ok else {}
        cr = setup.class_rcp
        rows.append(dict(mixture=mix, width=w, classes=k, seed=seed, particles=r.get("particles"),
                         bulk_pf=r.get("bulk_pf"), core_pf=r.get("bulk_core_pf"),
                         class_cost=cr["rcp_psd"] - cr["rcp_classes"], wall_s=st.wall_time_s,
                         status=st.status if st.ok else f"{st.status}/{st.failure}"))
    df = pd.DataFrame(rows)
    print_and_write(df, args.csv, "{:.4f}", f"fill of the paper case, side-periodic cell, bed {args.height:g} "
                                            "apparatus lengths tall")
    # the bulk PF: the core (floor and top layers cut) needs a bed many run diameters tall, which
    # the L-rich beds of 5 apparatus lengths are not
    col = "bulk_pf"
    print(f"\nwidth: {col} = PF_inf + a / w, one class per powder")
    for mix, g in df[df.classes == 1].groupby("mixture", sort=False):
        fit = fit_width(g, col)
        if fit:
            se = g.groupby("width")[col].sem().max()
            print(f"  {mix}: PF_inf {fit[0]:.4f}, a {fit[1]:+.4f}; within 0.5 point of the widest cell from width "
                  f"{fit[2]:g} (largest replicate SE {100 * se:.2f} points)")
    print(f"\nclasses: {col} = PF_psd - s * (what the classes lose in RCP)")
    for (mix, w), g in df.groupby(["mixture", "width"], sort=False):
        fit = fit_classes(g, col)
        if fit:
            k = f"from {fit[2]} classes" if fit[2] else f"by no class count up to {g.classes.max()}"
            print(f"  {mix} width {w:g}: PF_psd {fit[0]:.4f}, s {fit[1]:.3f}; within 0.5 point {k} (at "
                  f"{g.classes.max()} classes {100 * fit[1] * g.class_cost.min():.1f} points short)")


if __name__ == "__main__":
    main()
