#!/usr/bin/env python3
"""Is one run's own error honest? For a case and a set of effects, runs each (experiment,
mixture) on SEEDS seeds and prints, per observable, the mean, the SD over seeds and the rms of the
runs' own errors (Experiment.within_run_se: a bed's SE over quadrant columns, a plateau's with
its fit's, a heap's the larger of its sectors' spread and their line fits') — the error a
prediction carries with one replicate (issue #14). A ratio own/SD well below 1 means one run
claims more than it knows; min_own_over_sd is the worst single run. The tap runs' Hausner ratio
has its own error from its bed's columns' ratios (tap.py hausner_se) and, beside it,
rms_independent_se: the two PFs' own errors combined as if independent (its error before analysis
version 3). Cached under --work (a run cached by an older analysis is read again), dearest first.

    python benchmarks/seed_scatter.py --case tests/data/dem_case \\
        --effects '{"cohesion": {"cohesion_energy_density": 2e4}, "rolling_resistance": {"coefficient": 0.3}}' \\
        [--experiments tap,repose] [--mixtures 1:0,1:1,0:1] [--seeds 6] [--jobs 2] [--csv FILE]
        [--repose plate_diameters=24]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from packcli.case.dem_table import REPOSE_KEYS, with_contact  # noqa: E402
from packcli.case.loader import load_case  # noqa: E402
from packcli.dem.contact import contact_model  # noqa: E402
from packcli.dem.cost import forecast, probe  # noqa: E402
from packcli.dem.experiments import EXPERIMENTS, MEASURED_BY  # noqa: E402
from packcli.dem.profile import Profile  # noqa: E402
from packcli.dem.render import render  # noqa: E402
from packcli.dem.setup import build_setup  # noqa: E402
from packcli.effects import EFFECTS, effect  # noqa: E402
from packcli.errors import InputError  # noqa: E402
from tables import print_and_write, run_largest_first  # noqa: E402

# an observable's older own error beside the one a prediction carries: a heap's SE from the
# spread between its sectors alone (what a heap's error was before analysis version 2)
PART = {"repose_deg": "repose_between_sectors_sem"}


def independent_se(obs, result, own):
    """The Hausner ratio's error as the ratio of two independent PFs (relative errors in
    quadrature), or None for any other observable."""
    if obs != "hausner_ratio" or None in (own.get("tap_pf"), own.get("bulk_pf")):
        return None
    return result["hausner_ratio"] * math.hypot(own["tap_pf"] / result["tap_pf"], own["bulk_pf"] / result["bulk_pf"])


def scatter(case, settings, experiments, mixtures, seeds, *, first_seed=1, resolution="quick", jobs=2, work):
    """Run every (experiment, mixture) on ``seeds`` seeds; (runs table, summary table)."""
    version = Profile.from_env().version()
    jobs_ = []
    for exp in experiments:
        for mixture in mixtures:
            for seed in range(first_seed, first_seed + seeds):
                setup = build_setup(case, mixture, exp, resolution=resolution, seed=seed, settings=settings)
                jobs_.append((exp, mixture, seed, render(setup, version)))
    p = probe()
    done = run_largest_first([j[3] for j in jobs_], work, jobs, [forecast(j[3], {}, p) for j in jobs_])
    runs = []
    for (exp, mixture, seed, _), st in zip(jobs_, done):
        own = EXPERIMENTS[exp].within_run_se(st.result) if st.ok else {}
        for obs in [o for o, e in MEASURED_BY.items() if e == exp]:
            runs.append({"experiment": exp, "mixture": mixture, "observable": obs, "seed": seed,
                         "status": st.failure or st.status, "value": st.result.get(obs) if st.ok else None,
                         "own_se": own.get(obs), "part_se": st.result.get(PART.get(obs, "")),
                         "independent_se": independent_se(obs, st.result, own) if st.ok else None,
                         "wall_s": st.wall_time_s})
    df = pd.DataFrame(runs)
    rows = []
    for (exp, mixture, obs), g in df.groupby(["experiment", "mixture", "observable"], sort=False):
        ok = g[g.value.notna()]
        own = [x for x in ok.own_se if x is not None and math.isfinite(x)]
        part = [x for x in ok.part_se if x is not None and math.isfinite(x)]
        indep = [x for x in ok.independent_se if x is not None and math.isfinite(x)]
        sd = float(np.std(ok.value, ddof=1)) if len(ok) > 1 else math.nan
        rms_own = float(np.sqrt(np.mean(np.square(own)))) if own else math.nan
        rows.append({"mixture": mixture, "observable": obs, "runs": len(ok), "failed": len(g) - len(ok),
                     "mean": float(ok.value.mean()) if len(ok) else math.nan, "sd_over_seeds": sd,
                     "rms_own_se": rms_own, "own_over_sd": rms_own / sd if sd > 0 else math.nan,
                     "min_own_over_sd": min(own) / sd if own and sd > 0 else math.nan,
                     "min_sectors_only_over_sd": min(part) / sd if part and sd > 0 else math.nan,
                     "rms_independent_se": float(np.sqrt(np.mean(np.square(indep)))) if indep else math.nan,
                     "median_wall_s": float(g.wall_s.median())})
    return df, pd.DataFrame(rows)


def parse_effects(ap, effects_json: str) -> dict:
    """--effects' JSON as effect -> validated parameter values, or ap.error naming what is wrong."""
    try:
        given = json.loads(effects_json)
    except ValueError as exc:
        ap.error(f"--effects: not JSON ({exc})")
    if not isinstance(given, dict):
        ap.error("--effects: must be a JSON object of effect -> its parameters")
    out = {}
    for name, values in given.items():
        try:
            eff = effect(name, field="--effects")
        except InputError as exc:
            ap.error(str(exc))
        try:
            out[name] = eff.validate(values)
        except (InputError, TypeError, ValueError) as exc:
            ap.error(f"--effects: {name}: {exc}")
    return out


def with_effects(settings, effects: dict, ap):
    """``settings`` with every effect of ``effects`` (parse_effects) applied, in the order given;
    effects whose contact terms cannot share one contact line (as a model file's cannot,
    dem/models.py) are an ap.error rather than a traceback at the first render."""
    for name, values in effects.items():
        settings = EFFECTS[name].apply(settings, values)
    try:
        contact_model(settings.effects_on(), settings.contact.chosen_models())
    except InputError as exc:
        ap.error(f"--effects: {exc.detail}")
    return settings


def with_contact_items(ap, settings, items, refused=()):
    """``settings`` with the --contact KEY=VALUE ``items`` applied as a model file's [contact]
    table is (dem_table.with_contact: the same keys and ranges; restitution=0.8,
    rolling_model=epsd2, ...); a key in ``refused`` belongs to the benchmark's own variants."""
    table = {}
    for item in items:
        k, sep, x = item.partition("=")
        if not sep or not k:
            ap.error(f"--contact {item!r}: KEY=VALUE")
        if k in refused:
            ap.error(f"--contact {k}: set by this benchmark's variants")
        try:
            table[k] = float(x)
        except ValueError:
            table[k] = x  # a model choice (rolling_model, cohesion_model): with_contact checks it
    try:
        return with_contact(settings, table, file="--contact", field="")
    except InputError as exc:
        ap.error(str(exc))  # "--contact: KEY: what is wrong"


def repose_range_check(ap):
    """check(key, value, option): the ranges a case file's [dem.repose] is held to, else ap.error."""
    def check(k, x, option):
        lo, hi = REPOSE_KEYS[k]
        if not lo <= x <= hi:
            ap.error(f"{option}: {k}={x:g} is outside {lo:g}..{hi:g}")
    return check


def with_repose(ap, settings, items):
    """``settings`` with the --repose KEY=NUMBER ``items`` in its [dem.repose], each checked as a
    case file's would be (ap.error otherwise)."""
    extra = {}
    for item in items:
        k, _, v = item.partition("=")
        try:
            extra[k] = float(v)
        except ValueError:
            ap.error(f"--repose {item!r}: KEY=NUMBER")
    unknown = sorted(set(extra) - set(REPOSE_KEYS))
    if unknown:
        ap.error(f"not a [dem.repose] key: {', '.join(unknown)} (one of {', '.join(REPOSE_KEYS)})")
    check = repose_range_check(ap)
    for k, x in extra.items():
        check(k, x, "--repose")
    return dataclasses.replace(settings, repose={**settings.repose, **extra}) if extra else settings


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(ROOT / "tests" / "data" / "dem_case"))
    ap.add_argument("--effects", default="{}", help="JSON: effect -> its parameters, added to the case's [dem]")
    ap.add_argument("--experiments", default="tap,repose")
    ap.add_argument("--mixtures", default="1:0,1:1,0:1")
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--resolution", default="quick")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--work", default=str(Path(tempfile.gettempdir()) / "packcli-seed-scatter"))
    ap.add_argument("--repose", action="append", default=[], metavar="KEY=VALUE",
                    help="another [dem.repose] number (plate_diameters=24, ...)")
    ap.add_argument("--csv", help="write the summary here")
    args = ap.parse_args()
    case = load_case(args.case)
    settings = with_repose(ap, with_effects(case.dem, parse_effects(ap, args.effects), ap), args.repose)
    df, summary = scatter(case, settings, args.experiments.split(","),
                          args.mixtures.split(","), args.seeds, first_seed=args.first_seed,
                          resolution=args.resolution, jobs=args.jobs, work=args.work)
    print_and_write(df, None, "{:.4f}", f"runs (effects {args.effects})")
    print()
    print_and_write(summary, args.csv, "{:.4f}", "over seeds: the SD against one run's own error")


if __name__ == "__main__":
    main()
