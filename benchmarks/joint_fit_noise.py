#!/usr/bin/env python3
"""Does the joint calibration find two effects when every sweep scatters? A stand-in for the
pair twin that costs milliseconds: three mixtures' bulk PF and heap angle as smooth functions of
a cohesion energy density and a rolling-resistance coefficient (cohesion loosens the fines-rich
bed most and steepens every heap a little, rolling steepens the coarse heap most and loosens the
bed a little: the pair twin's valley, docs/results/pair-twin-landscape.csv), measured once with
half the measurements' sigmas of noise and "run" with the DEM's: each sweep's every point drawn
afresh with SD --bed-noise and --heap-noise, default 0.003 and 1.5 deg against the measurements'
0.004 and 1.0 deg (0.75 and 1.5 sigmas). The twins' runs scatter about that much against their
synthesised sigmas, which hold the truth's own scatter: over seeds one bed of the pair truth by
0.002-0.011 in PF (docs/results/bed-seed-scatter-pair.csv), one heap on the twins' 24-diameter
plate by 2.6-3.7 deg (heap-plate-size.csv). Per method and budget of sweeps, over --draws
draws of both noises: how often both strengths come out within 30 % of the truth's (issue #14's bar), the
median error of each, the RMS of (fitted - true) / stated sigma, how often the truth lies inside
the fit's stated 99 % confidence region (``covered_99``: the Mahalanobis distance in log10 of the
parameters, with the stated correlation, under chi^2 with two degrees of freedom; the surface
method only, which states a correlation), and the sweeps spent.

Methods: ``surface``, packcli calibrate's joint fit (loop/calibrate.py fit_jointly: a response
surface through all sweeps); ``differences``, what it did before 2026-12-18: scipy's
least_squares (trust-region reflective, xtol = ftol = 1e-3) on forward differences of 0.15
decades, the best single sweep evaluated the answer and the Gauss-Newton sigma at the Jacobian
nearest it (the points weighted by the measurements' and the runs' errors, scaled by chi^2/dof
above one, as calibrate had it).

    python benchmarks/joint_fit_noise.py [--draws 48] [--budgets 4,9,20] [--csv FILE]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from packcli.loop.calibrate import JACOBIAN_STEP, chi2_of, fit_jointly  # noqa: E402
from tables import print_and_write  # noqa: E402

TRUTH = (2e4, 0.3)  # the pair twin's (J/m3, 1)
BOUNDS = [(2e4 / 30 * 2.5, 2.5e5), (0.01, 1.0)]  # probe / 30 .. 10 x probe, as calibrate searches
WEIGHT = {"1:0": 1.0, "1:1": 0.6, "0:1": 0.3}  # how strongly each mixture feels cohesion (fines-rich most)
SIGMA = {"bulk_pf": 0.004, "repose_deg": 1.0}  # the measurements' (the twins' synth)


def responses(mixture, k, mu):
    """(bulk PF, heap angle) of a mixture at cohesion k and rolling mu; both bend (powers < 1)."""
    w = WEIGHT[mixture]
    bulk = 0.62 - 0.05 * w * (k / 5e4) ** 0.7 - 0.03 * mu * (1.2 - w)
    heap = 15.0 + 25.0 * (1.2 - w) * mu**0.8 + 8.0 * w * (k / 5e4) ** 0.8
    return bulk, heap


def measured(draw):
    rng = np.random.default_rng([draw, 0])
    cal = []
    for m in WEIGHT:
        b, h = responses(m, *TRUTH)
        cal += [(m, "bulk_pf", b + rng.normal(0, SIGMA["bulk_pf"] / 2), SIGMA["bulk_pf"]),
                (m, "repose_deg", h + rng.normal(0, SIGMA["repose_deg"] / 2), SIGMA["repose_deg"])]
    return cal


def sweep_of(draw, cal, evals, bed_noise, heap_noise):
    """evaluate(values): one noisy 'sweep' (the same strengths give the same draw), recorded."""
    def evaluate(xs):
        k, mu = (float(x) for x in xs)
        rng = np.random.default_rng([draw, 1, int(round(math.log10(k) * 1e6)), int(round((math.log10(mu) + 3) * 1e6))])
        pred = {}
        for m in WEIGHT:
            b, h = responses(m, k, mu)
            pred[(m, "bulk_pf")] = (b + rng.normal(0, bed_noise), bed_noise)
            pred[(m, "repose_deg")] = (h + rng.normal(0, heap_noise), heap_noise)
        evals.append(((k, mu), *chi2_of(cal, pred)))
        return pred
    return evaluate


class _Budget(Exception):
    pass


def by_differences(cal, evaluate, evals, max_evals, run_se):
    """The joint fit as calibrate had it before: least_squares on forward differences."""
    from scipy.optimize import least_squares

    lo = np.log10([b[0] for b in BOUNDS])
    hi = np.log10([b[1] for b in BOUNDS])
    seen, jac = {}, {}

    def residuals(u):
        key = tuple(np.round(u, 9))
        if key not in seen:
            if len(evals) >= max_evals:
                raise _Budget
            pred = evaluate(10.0 ** np.asarray(u))
            seen[key] = np.array([(m - pred[(mix, o)][0]) / s for mix, o, m, s in cal])
        return seen[key]

    def jacobian(u):
        f0 = residuals(u)
        cols = []
        for i in range(len(u)):
            h = JACOBIAN_STEP if u[i] + JACOBIAN_STEP <= hi[i] else -JACOBIAN_STEP
            du = np.array(u, float)
            du[i] += h
            cols.append((residuals(du) - f0) / h)
        jac[tuple(u)] = np.column_stack(cols)
        return jac[tuple(u)]

    try:
        least_squares(residuals, (lo + hi) / 2, jac=jacobian, bounds=(lo, hi), method="trf", x_scale=1.0,
                      xtol=1e-3, ftol=1e-3, max_nfev=max_evals)
    except _Budget:
        pass
    best = np.log10(min(evals, key=lambda e: e[1])[0])
    at = min(jac, key=lambda k: float(np.sum((np.array(k) - best) ** 2)))
    # as calibrate weighed it: each point by its measurement's and the run's errors together, the
    # covariance scaled by chi^2 per degree of freedom where that is above one
    sigma = np.array([c[3] for c in cal])
    total = sigma / np.hypot(sigma, np.array([run_se[c[1]] for c in cal]))
    J = jac[at] * total[:, None]
    cov = np.linalg.pinv(J.T @ J)
    f = seen[tuple(np.round(at, 9))] * total
    cov *= max(1.0, float(f @ f) / (len(f) - len(at)))
    sd = np.sqrt(np.diag(cov))
    x = 10.0**best
    return list(x), [float(xi * (10.0**s - 10.0**-s) / 2) for xi, s in zip(x, sd)]


def covered(values, sigmas, corr, level=0.99) -> bool:
    """Whether TRUTH lies inside the fit's stated ``level`` confidence region: the sigmas as
    calibrate states them (x (10^s - 10^-s) / 2 for s in log10) taken back to log10, with the
    stated correlation."""
    from scipy.stats import chi2

    if corr is None or not np.all(np.isfinite(sigmas)):
        return False
    s = np.array([math.asinh(sg / v) / math.log(10) for v, sg in zip(values, sigmas)])
    d = np.log10(np.array(values) / np.array(TRUTH))
    cov = np.array(corr) * np.outer(s, s)
    return float(d @ np.linalg.solve(cov, d)) < chi2.ppf(level, len(d))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=48)
    ap.add_argument("--budgets", default="4,9,20", help="sweeps per fit, comma-separated")
    ap.add_argument("--bed-noise", type=float, default=0.003)
    ap.add_argument("--heap-noise", type=float, default=1.5)
    ap.add_argument("--csv", help="write the table here")
    args = ap.parse_args()
    rows = []
    for budget in (int(b) for b in args.budgets.split(",")):
        for method in ("surface", "differences"):
            fits = []
            for draw in range(args.draws):
                cal, evals = measured(draw), []
                evaluate = sweep_of(draw, cal, evals, args.bed_noise, args.heap_noise)
                corr = None
                if method == "surface":
                    values, sigmas, corr = fit_jointly(BOUNDS, ["k", "mu"], cal, evaluate, evals, budget, [])
                else:
                    values, sigmas = by_differences(cal, evaluate, evals, budget,
                                                    {"bulk_pf": args.bed_noise, "repose_deg": args.heap_noise})
                off = [v / t - 1 for v, t in zip(values, TRUTH)]
                z = [(v - t) / s for v, t, s in zip(values, TRUTH, sigmas)]
                fits.append((off, z, len(evals), covered(values, sigmas, corr)))
            off = np.array([f[0] for f in fits])
            z = np.array([f[1] for f in fits])
            rows.append({"method": method, "budget": budget, "draws": args.draws,
                         "within_30pct": float(np.mean(np.all(np.abs(off) < 0.3, axis=1))),
                         "median_off_cohesion": float(np.median(np.abs(off[:, 0]))),
                         "median_off_rolling": float(np.median(np.abs(off[:, 1]))),
                         "rms_z_cohesion": float(np.sqrt(np.nanmean(z[:, 0] ** 2))),
                         "rms_z_rolling": float(np.sqrt(np.nanmean(z[:, 1] ** 2))),
                         "covered_99": float(np.mean([f[3] for f in fits])) if method == "surface" else math.nan,
                         "mean_sweeps": float(np.mean([f[2] for f in fits]))})
    print_and_write(pd.DataFrame(rows), args.csv, "{:.3g}",
                    f"two effects fitted jointly on noisy sweeps (bed {args.bed_noise}, heap {args.heap_noise} deg "
                    f"per sweep; measurements {SIGMA['bulk_pf']}, {SIGMA['repose_deg']} deg)")


if __name__ == "__main__":
    main()
