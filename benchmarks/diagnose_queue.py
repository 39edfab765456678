"""How busy a diagnosis keeps the cores: its runs (the model, each candidate's probe and
reference) as one sweep per model and experiment after another, as diagnose ran them before
issue #14, against one queue, dearest first (dem/sweep.py run_queue). Fresh copies of the test
case, the two ways alternated, medians over the repeats.

    python benchmarks/diagnose_queue.py [--repeats 3] [--jobs 2] [--csv docs/results/diagnose-queue.csv]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from packcli.case.loader import load_case  # noqa: E402
from packcli.dem.sweep import run_queue, run_sweep  # noqa: E402
from packcli.effects import EFFECTS  # noqa: E402
from packcli.loop.diagnose import probe_models  # noqa: E402
from packcli.dem.models import load_model  # noqa: E402
from tables import print_and_write  # noqa: E402

CANDIDATES = ("cohesion", "rolling_resistance", "wall_friction", "adhesion_eepa")
PLAN = {"tap": ["1:0", "1:1", "0:1"], "repose": ["1:0", "1:1", "0:1"]}


def requests(case):
    base = load_model(case, "baseline")
    models = [(base.settings, base.name)] + [m for n in CANDIDATES for m in probe_models(EFFECTS[n], base)]
    return [(s, name, [exp], mixtures) for s, name in models for exp, mixtures in PLAN.items()]


def fresh(tmp: Path, i: int):
    d = tmp / f"case{i}"
    shutil.copytree(ROOT / "tests" / "data" / "dem_case", d)
    return load_case(d)


def one_after_another(case, jobs):
    t0, busy = time.monotonic(), 0.0
    for s, name, exps, mixtures in requests(case):
        res = run_sweep(case, exps, mixtures, resolution="quick", jobs=jobs, settings=s, model=name)
        busy += sum(st.wall_time_s for st in res.runs if not st.cached)
    return time.monotonic() - t0, busy


def one_queue(case, jobs):
    q = run_queue(case, requests(case), resolution="quick", jobs=jobs)
    return q.wall_time_s, q.busy_s


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--csv")
    a = ap.parse_args()
    rows = {"one sweep after another": [], "one queue, dearest first": []}
    with tempfile.TemporaryDirectory() as tmp:
        n_runs = sum(len(m) for *_, m in requests(fresh(Path(tmp), -1)))
        for rep in range(a.repeats):
            for i, (way, fn) in enumerate((("one sweep after another", one_after_another),
                                           ("one queue, dearest first", one_queue))):
                wall, busy = fn(fresh(Path(tmp), 2 * rep + i), a.jobs)
                rows[way].append((wall, busy / (a.jobs * wall)))
    import pandas as pd

    seq = statistics.median(w for w, _ in rows["one sweep after another"])
    table = pd.DataFrame([{"way": way, "runs": n_runs, "jobs": a.jobs, "repeats": len(v),
                           "wall_s_median": statistics.median(w for w, _ in v),
                           "utilisation_median": statistics.median(u for _, u in v),
                           "wall_vs_one_after_another": statistics.median(w for w, _ in v) / seq}
                          for way, v in rows.items()])
    print_and_write(table, a.csv, title="the runs of a diagnosis of the test case (quick), fresh copies, alternated")


if __name__ == "__main__":
    main()
