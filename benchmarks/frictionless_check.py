#!/usr/bin/env python3
"""The DEM against hard-sphere theory: frictionless, cohesionless spheres (friction 0, no rolling
resistance) poured into the side-periodic cell settle near random close packing; their packing
fraction beside the Farr-Groot RCP of the very same size classes (`rcp:classes=`). Prints a table;
``--csv FILE`` writes it.

    python benchmarks/frictionless_check.py [--width 8] [--height 8] [--seeds 1,2] [--jobs 2]

Cases: the test case's one size (0:1), its 1:1 mixture (size ratio 1.9), a bidisperse mix at
size ratio 3.9 (the paper's D50s, equal volumes) built as a case of its own, and the paper's S
powder alone (8:0) as ``--s-classes`` size classes, in a cell counted in its own D50
(``apparatus = "mixture"``; 0 leaves it out).
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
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
from packcli.dem.setup import build_setup, class_sizes  # noqa: E402
from packcli.effects import EFFECTS  # noqa: E402
from packcli.particles.rcp import rcp_fraction  # noqa: E402
from tables import print_and_write  # noqa: E402

TEST_CASE = ROOT / "tests" / "data" / "dem_case"
PAPER_CASE = ROOT / "cases" / "fe-amorphous-bimodal"


# no rolling resistance between particles nor along the walls (the floor)
NO_ROLLING = {"rolling_resistance": {"coefficient": 0.0}, "wall_rolling_resistance": {"coefficient": 0.0}}


def frictionless(settings, width: float, height: float):
    s = settings
    for name, values in NO_ROLLING.items():
        s = EFFECTS[name].apply(s, values)
    return dataclasses.replace(s, contact=dataclasses.replace(s.contact, friction=0.0), container="periodic",
                               container_diameters=width, bed_height_diameters=height, max_settle_time_s=2.0)


def ratio_case(tmp: Path, coarse_um: float, ratio: float) -> Path:
    """The test case with its fine powder made coarse/ratio: a bidisperse mix at that size ratio."""
    d = tmp / f"ratio{ratio:g}"
    shutil.copytree(TEST_CASE, d)
    text = (d / "case.toml").read_text().replace("diameter_um = 40.0", f"diameter_um = {coarse_um / ratio:.6g}")
    (d / "case.toml").write_text(text)
    return d


def class_rcp(setup) -> float:
    return rcp_fraction(*class_sizes(setup.classes, 1.0))  # RCP is scale-free


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=float, default=8.0, help="cell width in coarse diameters")
    ap.add_argument("--height", type=float, default=8.0, help="bed height in coarse diameters")
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--s-classes", type=int, default=3, help="size classes of the S powder run (0: no S run)")
    ap.add_argument("--only-s", action="store_true", help="the S powder run alone")
    ap.add_argument("--csv")
    args = ap.parse_args()
    seeds = [int(x) for x in args.seeds.split(",")]
    version = Profile.from_env().version()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        runs = [] if args.only_s else [
            ("one size", load_case(TEST_CASE), "0:1", {}), ("ratio 1.9, 1:1", load_case(TEST_CASE), "1:1", {}),
            ("ratio 3.9, 1:1", load_case(ratio_case(tmp, 75.0, 3.9)), "1:1", {})]
        if args.s_classes:
            runs.append((f"S powder, {args.s_classes} classes", load_case(PAPER_CASE), "8:0",
                         {"apparatus": "mixture", "classes_per_powder": args.s_classes}))
        jobs = []
        for label, case, mix, extra in runs:
            s = dataclasses.replace(frictionless(case.dem, args.width, args.height), **extra)
            for seed in seeds:
                setup = build_setup(case, mix, "fill", resolution="quick", seed=seed, settings=s)
                jobs.append((label, seed, setup, render(setup, version)))
        with ThreadPoolExecutor(args.jobs) as pool:
            out = list(pool.map(lambda j: execute(j[3], tmp / "runs", timeout_s=7200, read_results=read_results), jobs))
    rows = []
    for (label, seed, setup, _), st in zip(jobs, out):
        r = st.result if st.ok else {}
        rows.append(dict(case=label, seed=seed, particles=r.get("particles"), bulk_pf=r.get("bulk_pf"),
                         core_pf=r.get("bulk_core_pf"), rcp_same_classes=class_rcp(setup),
                         status=st.status if st.ok else f"{st.status}/{st.failure}"))
    import pandas as pd

    df = pd.DataFrame(rows)
    df["bulk_minus_rcp_points"] = 100 * (df.bulk_pf - df.rcp_same_classes)
    print_and_write(df, args.csv, "{:.4f}",
                    f"frictionless spheres, side-periodic cell {args.width:g} x {args.height:g} coarse diameters")


if __name__ == "__main__":
    main()
