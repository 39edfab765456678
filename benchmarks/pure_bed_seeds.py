#!/usr/bin/env python3
"""The paper case's L bed (0:8) over seeds: how far one tap run's PF lands from another's, and
what the L powder's shape and the particles' friction do to it beside that scatter. Tap runs at
quick resolution (the 0:8 bed is 73 particles there; rods of 2 or 3 spheres each), SEEDS seeds per
variant, side by side; prints each run and a summary, and writes the runs as CSV.

    python benchmarks/pure_bed_seeds.py [--seeds 4] [--jobs 2] [--csv docs/results/paper-l-bed-seeds.csv]
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from packcli.case.loader import load_case  # noqa: E402
from packcli.dem.experiments import read_results  # noqa: E402
from packcli.dem.profile import Profile  # noqa: E402
from packcli.dem.render import render  # noqa: E402
from packcli.dem.runner import execute  # noqa: E402
from packcli.dem.setup import build_setup  # noqa: E402
from packcli.effects import EFFECTS  # noqa: E402

# variant -> effects added to the case's baseline: the L powder as rods (effects/shape.py: 2
# spheres up to aspect 2, 3 from 2 to 3) and the particles' friction below the ASSUMED 0.5
VARIANTS = {
    "spheres": {},
    "rods 2.0": {"shape": {"aspect_ratio": 2.0}},
    "rods 2.5": {"shape": {"aspect_ratio": 2.5}},
    "rods 3.0": {"shape": {"aspect_ratio": 3.0}},
    "friction 0.2": {"particle_friction": {"coefficient": 0.2}},
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(ROOT / "cases" / "fe-amorphous-bimodal"))
    ap.add_argument("--mixture", default="0:8")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--csv", type=Path, help="write the runs here")
    args = ap.parse_args()
    case = load_case(args.case)
    version = Profile.from_env().version()
    measured = case.measurements
    measured = measured[(measured.observable == "tap_pf") & (measured.mixture == args.mixture)].value
    jobs = []
    for name, effects in VARIANTS.items():
        s = case.dem
        for e, values in effects.items():
            s = EFFECTS[e].apply(s, EFFECTS[e].validate(values))
        for seed in range(1, args.seeds + 1):
            setup = build_setup(case, args.mixture, "tap", resolution="quick", seed=seed, settings=s)
            jobs.append((name, seed, render(setup, version)))
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.jobs) as pool:
        out = list(pool.map(lambda j: execute(j[2], Path(tmp), timeout_s=3600, read_results=read_results), jobs))
    rows = []
    for (name, seed, _), st in zip(jobs, out):
        res = st.result if st.ok else {}
        rows.append({"variant": name, "mixture": args.mixture, "seed": seed, "status": st.failure or st.status,
                     "particles": res.get("particles"), "bulk_pf": res.get("bulk_pf"), "tap_pf": res.get("tap_pf"),
                     "tap_pf_last": res.get("tap_pf_last"), "plateau_reached": res.get("plateau_reached"),
                     # the run's own errors: the compaction fit's plateau SE, the tapped and the
                     # poured bed's SE over quadrant columns (what a prediction carries, tap.py)
                     "tap_pf_fit_se": res.get("tap_pf_se"), "tap_pf_last_sem": res.get("tap_pf_last_sem"),
                     "bulk_pf_sem": res.get("bulk_pf_sem"),
                     "wall_time_s": round(st.wall_time_s or 0.0, 1)})
    print(f"{args.mixture} tap runs at quick, PF in %; measured (Table 2): "
          f"{100 * float(measured.iloc[0]):.2f}" if len(measured) else "")
    print(f"{'variant':<14} {'seed':>4} {'particles':>9} {'bulk':>7} {'tap':>7} {'last':>7} plateau")
    for r in rows:
        def f(k):
            return f"{100 * r[k]:.2f}" if r[k] is not None else r["status"]
        print(f"{r['variant']:<14} {r['seed']:>4} {r['particles'] or '':>9} {f('bulk_pf'):>7} {f('tap_pf'):>7} "
              f"{f('tap_pf_last'):>7} {r['plateau_reached']}")
    print(f"\n{'variant':<14} {'tap mean':>9} {'SD':>6} {'SE':>6} {'bulk mean':>10}")
    for name in VARIANTS:
        taps = [100 * r["tap_pf"] for r in rows if r["variant"] == name and r["tap_pf"] is not None]
        bulks = [100 * r["bulk_pf"] for r in rows if r["variant"] == name and r["bulk_pf"] is not None]
        if len(taps) > 1:
            sd = statistics.stdev(taps)
            print(f"{name:<14} {statistics.mean(taps):>9.2f} {sd:>6.2f} {sd / len(taps) ** 0.5:>6.2f} "
                  f"{statistics.mean(bulks):>10.2f}")
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
