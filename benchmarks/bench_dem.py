#!/usr/bin/env python3
"""DEM pipeline benchmarks. Prints tables; measures side by side in one run; medians.

    python benchmarks/bench_dem.py            # everything but the paper sweep (~3 min)
    python benchmarks/bench_dem.py --paper    # also report the paper-case sweep from its manifest

1. tool overhead (render + parse + analyse) against LIGGGHTS wall time of the same deck
2. the time step as a fraction of the Rayleigh time, and what limited it
3. the settle gate against a fixed-step run: steps and the packing fraction each gives
4. dump parse + core packing fraction of a synthetic 1 M-sphere dump
5. --jobs 2 against serial throughput
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from packcli.analysis.packing import Container, bulk_packing_fraction, core_packing_fraction  # noqa: E402
from packcli.case.loader import load_case  # noqa: E402
from packcli.dem.experiments import read_results  # noqa: E402
from packcli.dem.profile import Profile  # noqa: E402
from packcli.dem.render import render  # noqa: E402
from packcli.dem.runner import execute  # noqa: E402
from packcli.dem.setup import build_setup  # noqa: E402
from packcli.io.liggghts_dump import Frame, read_dump, write_dump  # noqa: E402

CASE = ROOT / "tests" / "data" / "dem_case"


def table(title, header, rows):
    print(f"\n{title}")
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(header)]
    print("  " + "  ".join(str(h).ljust(w) for h, w in zip(header, widths)))
    for r in rows:
        print("  " + "  ".join(str(c).ljust(w) for c, w in zip(r, widths)))


def overhead(case, version, reps=3):
    rows, ratios = [], []
    for i in range(reps):
        t0 = time.perf_counter()
        r = render(build_setup(case, "1:1", "tap", resolution="quick", seed=100 + i), version)
        t_render = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as tmp:
            st = execute(r, Path(tmp), timeout_s=600)
            t0 = time.perf_counter()
            read_results(Path(st.folder), r.meta)
            t_analyse = time.perf_counter() - t0
        tool = t_render + t_analyse
        ratios.append(tool / st.wall_time_s)
        rows.append((i + 1, f"{t_render * 1e3:.1f}", f"{t_analyse * 1e3:.1f}", f"{st.wall_time_s:.2f}",
                     f"{100 * tool / st.wall_time_s:.2f} %"))
    table("1. tool overhead vs LIGGGHTS (tap, 1:1, quick; target <= 2 %)",
          ["rep", "render ms", "parse+analyse ms", "LIGGGHTS s", "overhead"], rows)
    print(f"  median overhead {100 * statistics.median(ratios):.2f} %")


def timestep(case):
    rows = []
    for mix in case.mixtures:
        for exp in ("fill", "tap", "repose"):
            s = build_setup(case, mix, exp, resolution="quick")
            ts = s.timestep
            rows.append((mix, exp, f"{s.dt:.3g}", f"{ts['fraction_of_rayleigh']:.3f}", f"{ts['fraction_of_hertz']:.3f}",
                         ts["limited_by"], f"{100 * ts['overlap_ratio']:.1f} %"))
    table("2. time step (dt / Rayleigh time of the smallest particle, Hertz at the highest impact speed)",
          ["mixture", "exp", "dt s", "dt/t_R", "dt/t_H", "limited by", "impact overlap"], rows)


def settle_gate(case, version):
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        gated = render(build_setup(case, "1:1", "fill", resolution="quick"), version)
        st = execute(gated, Path(tmp) / "g", timeout_s=600, read_results=read_results)
        steps_gate = _steps(Path(st.folder))
        # fixed steps: a gate that never closes, capped at the same max time (a "generous" fixed run)
        s = dataclasses.replace(case.dem, settle_ke_ratio=1e-300)
        fixed = render(build_setup(case, "1:1", "fill", resolution="quick", settings=s), version)
        st2 = execute(fixed, Path(tmp) / "f", timeout_s=1200)
        res2 = read_results(Path(st2.folder), fixed.meta)
        steps_fixed = _steps(Path(st2.folder))
        rows.append(("settle gate", steps_gate, f"{st.wall_time_s:.1f}", f"{st.result['bulk_pf']:.4f}"))
        rows.append(("fixed steps (cap)", steps_fixed, f"{st2.wall_time_s:.1f}", f"{res2['bulk_pf']:.4f}"))
    table("3. settle gate vs fixed-step run (fill, 1:1, quick)", ["run", "steps", "wall s", "bulk PF"], rows)
    print(f"  steps saved by the gate: {100 * (1 - steps_gate / steps_fixed):.0f} %")


def _steps(folder: Path) -> int:
    import re

    txt = (folder / "stdout.txt").read_text()
    return max(int(m) for m in re.findall(r"^PACKCLI chunk \S+ (\d+)", txt, re.M))


def big_dump(n=1_000_000, reps=3):
    rng = np.random.default_rng(0)
    R, H, r = 1.0, 2.0, 0.01
    rho, t = R * np.sqrt(rng.random(n)), rng.uniform(0, 2 * np.pi, n)
    data = np.column_stack([np.arange(1, n + 1), np.ones(n), rho * np.cos(t), rho * np.sin(t), rng.uniform(0, H, n),
                            np.full(n, r)])
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "big.dump"
        write_dump(p, [Frame(0, np.array([[-1, 1], [-1, 1], [0, 2]], float), ["id", "type", "x", "y", "z", "radius"], data)])
        size = p.stat().st_size
        for _ in range(reps):
            t0 = time.perf_counter()
            fr = read_dump(p)[-1]
            t1 = time.perf_counter()
            x, y, z, rr = fr.spheres()
            c = Container("cylinder", radius=R)
            b = bulk_packing_fraction(x, y, z, rr, c)
            core = core_packing_fraction(x, y, z, rr, c, bed_height=b["bed_height"])
            t2 = time.perf_counter()
            times.append((t1 - t0, t2 - t1))
    parse = statistics.median(t[0] for t in times)
    ana = statistics.median(t[1] for t in times)
    table(f"4. 1 M-sphere dump ({size / 1e6:.0f} MB text; target parse + core PF <= 2 s)",
          ["parse s", "bulk+core PF s", "total s", "core PF (expect ~%.4f)" % (n * 4 / 3 * np.pi * r**3 / (np.pi * R * R * H))],
          [(f"{parse:.2f}", f"{ana:.2f}", f"{parse + ana:.2f}", f"{core['pf']:.4f}")])


def jobs(case, version, n=4):
    runs = [render(build_setup(case, "0:1", "tap", resolution="quick", seed=200 + i), version) for i in range(n)]
    out = []
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            with ThreadPoolExecutor(workers) as pool:
                list(pool.map(lambda r: execute(r, Path(tmp), timeout_s=600), runs))
            out.append(time.perf_counter() - t0)
    table(f"5. throughput, {n} tap runs (target --jobs 2 >= 1.8x serial)", ["jobs", "wall s", "runs/min"],
          [(1, f"{out[0]:.1f}", f"{60 * n / out[0]:.1f}"), (2, f"{out[1]:.1f}", f"{60 * n / out[1]:.1f}")])
    print(f"  speed-up {out[0] / out[1]:.2f}x")


def paper():
    case = load_case(ROOT / "cases" / "fe-amorphous-bimodal")
    rows = []
    for res in ("quick", "default", "fine"):
        m = case.results_dir() / "dem" / "baseline" / res / "manifest.json"
        if not m.exists():
            continue
        doc = json.loads(m.read_text())
        runs = doc["runs"]
        import pandas as pd

        tab = pd.read_csv(m.parent / "results.csv")
        sem = tab[tab.observable.isin(["tap_pf", "bulk_pf"])]["sem"].dropna()
        rows.append((res, len(runs), sum(r["status"] == "finished" for r in runs), f"{doc['wall_time_s'] / 60:.1f}",
                     f"{100 * sem.max():.2f}" if len(sem) else "n/a"))
    table("6. paper-case sweep (from its manifest; target default <= 20 min, replicate sem <= 0.5 points)",
          ["resolution", "runs", "finished", "wall min (last sweep, cached runs count 0)", "max PF sem, points"], rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paper", action="store_true", help="report the paper-case sweep manifests")
    ap.add_argument("--skip-runs", action="store_true", help="only the parts that need no LIGGGHTS run")
    args = ap.parse_args()
    case = load_case(CASE)
    version = Profile.from_env().version()
    print(f"LIGGGHTS {version}; numpy {np.__version__}")
    timestep(case)
    big_dump()
    if not args.skip_runs:
        overhead(case, version)
        settle_gate(case, version)
        jobs(case, version)
    if args.paper:
        paper()


if __name__ == "__main__":
    main()
