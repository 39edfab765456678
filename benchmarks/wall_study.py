#!/usr/bin/env python3
"""Wall study: the paper case's mixtures in the cylinder and in a side-periodic cell of the same
width, one tap run each, side by side (quick resolution by default). Prints a table.

    python benchmarks/wall_study.py [--resolution quick] [--jobs 2]
"""

from __future__ import annotations

import argparse
import dataclasses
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(ROOT / "cases" / "fe-amorphous-bimodal"))
    ap.add_argument("--resolution", default="quick")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    case = load_case(args.case)
    version = Profile.from_env().version()
    meas = case.measurements
    tap = {r.mixture: r.value for r in meas[meas.observable == "tap_pf"].itertuples()}
    jobs = []
    for cont in ("cylinder", "periodic"):
        s = dataclasses.replace(case.dem, container=cont)
        for mix in case.mixtures:
            jobs.append((cont, mix, render(build_setup(case, mix, "tap", resolution=args.resolution, settings=s),
                                           version)))
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.jobs) as pool:
        out = list(pool.map(lambda j: execute(j[2], Path(tmp), timeout_s=3600, read_results=read_results), jobs))
    res = {(c, m): st for (c, m, _), st in zip(jobs, out)}
    print(f"tap runs at resolution {args.resolution}; PF in %")
    print(f"{'mixture':<8} {'measured tap':>12} {'cyl bulk':>9} {'cyl tap':>8} {'per bulk':>9} {'per tap':>8}")
    for mix in case.mixtures:
        c, p = res[("cylinder", mix)], res[("periodic", mix)]

        def f(st, k):
            return f"{100 * st.result[k]:.2f}" if st.ok and k in st.result else st.failure or st.status
        m = f"{100 * tap[mix]:.2f}" if mix in tap else ""
        print(f"{mix:<8} {m:>12} {f(c, 'bulk_pf'):>9} {f(c, 'tap_pf'):>8} {f(p, 'bulk_pf'):>9} {f(p, 'tap_pf'):>8}")


if __name__ == "__main__":
    main()
