"""``packcli calibrate``: fit an added effect's parameter on chosen observables over real DEM
runs, write the new model file, and predict the other observables — calibration and validation
errors reported apart, never merged.

The fit is a bounded one-dimensional minimisation (scipy's bounded Brent method, few
evaluations: each is a sweep) of chi^2 on the calibration points, weighted by the measurements'
uncertainties (not the evaluation's own replicate scatter, which would reward noisy runs); the
uncertainty is where a parabola through the evaluations near the minimum rises by one (Delta
chi^2 = 1), so it holds the measurement error, not the DEM's replicate noise. Failed or
unsettled runs give no number (with a message); a value that leaves a calibration point without
one counts as infeasible, so it cannot win by having fewer terms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from ..dem.experiments import MEASURED_BY
from ..dem.models import load_model, write_model
from ..errors import CalculationFailed, InputError
from ..observables import display
from .predict import plan_of, predict

MISSING_PENALTY = 1e6  # chi^2 added per calibration point without a number


@dataclass
class Calibration:
    model: str  # the new model's name
    effect: str
    parameter: str
    unit: str
    value: float
    sigma: float
    bounds: tuple
    evaluations: list  # (value, chi2, n points)
    calibration: dict  # observable -> {before, after} metrics
    validation: dict
    model_file: str
    messages: list = field(default_factory=list)
    z_rmse: dict = field(default_factory=dict)  # set -> {before, after}: RMS of residual/sigma over the set


def _z_rmse(points, pred):
    z = [(m - pred[(mix, o)][0]) / math.hypot(s, pred[(mix, o)][1]) for mix, o, m, s in points if (mix, o) in pred]
    return float(np.sqrt(np.mean(np.square(z)))) if z else float("nan")


def _metrics(points, pred):
    out = {}
    for obs in sorted({p[1] for p in points}):
        res = [(m - pred[(mix, o)][0]) for mix, o, m, s in points if o == obs and (mix, o) in pred]
        if res:
            r = np.array(res) * display(obs)[0]
            out[obs] = {"n": len(r), "rmse": float(np.sqrt(np.mean(r**2))), "bias": float(r.mean())}
    return out


def chi2_of(cal, pred) -> tuple[float, int]:
    """(chi^2, points with a number) of predictions against calibration points (mixture,
    observable, measured, sigma). Weighted by the measurement's sigma alone: with the
    evaluation's own replicate SEM in the denominator a noisier evaluation looks better
    (measured on the paper case: S repose 26.3 +- 2.7 deg beat 29.2 +- 0.1 deg and stopped the
    search far below the angle). A point without a number costs MISSING_PENALTY: a value at which
    a measured point gives none (a funnel that arches where the real powder flowed) cannot win
    by having fewer terms."""
    terms = [((m - pred[(mix, o)][0]) / s) ** 2 for mix, o, m, s in cal if (mix, o) in pred]
    return float(np.sum(terms)) + MISSING_PENALTY * (len(cal) - len(terms)), len(terms)


def _request(case, model_name, effect_name, on, bounds):
    """The checked calibration request: (effect, its parameter, base model, measurements, bounds)."""
    from ..effects import EFFECTS

    if effect_name not in EFFECTS:
        raise InputError(f"unknown effect {effect_name!r} (known: {', '.join(EFFECTS)})", field="--add")
    eff = EFFECTS[effect_name]
    if len(eff.parameters) != 1:
        raise InputError(f"{effect_name} has {len(eff.parameters)} parameters; calibrate fits one", field="--add")
    p = eff.parameters[0]
    if p.integer:
        raise InputError(f"{effect_name}'s {p.name} is a count, not a continuous parameter: compare models with "
                         "each count instead", field="--add")
    base = load_model(case, model_name)
    if effect_name in base.effects:
        raise InputError(f"{base.name} already has {effect_name}", field="--add")
    meas = case.measurements
    meas = meas[(meas.outcome.astype(str) == "") & meas.observable.isin(list(MEASURED_BY))]
    for o in on:
        if o not in set(meas.observable):
            raise InputError(f"no measured {o} to calibrate on (measured: {', '.join(sorted(set(meas.observable)))})",
                             field="--on")
    # search in log space between probe/30 and 10 x probe (within the physical range): a parameter
    # such as a cohesion energy density spans decades, and the bounded method then needs few runs
    lo, hi = bounds or (max(p.lo, p.probe / 30.0), min(p.hi, 10 * p.probe))
    if not (p.lo <= lo < hi <= p.hi and lo > 0):
        raise InputError(f"bounds must be positive and lie in the physical range {p.lo:g}..{p.hi:g}",
                         field="--bounds")
    return eff, p, base, meas, (lo, hi)


def calibrate(case, model_name, effect_name, on, *, resolution="quick", jobs=1, bounds=None, max_evals=8,
              replicates=None):
    on = list(on)
    eff, p, base, meas, (lo, hi) = _request(case, model_name, effect_name, on, bounds)
    cal = [(r.mixture, r.observable, r.value, r.uncertainty) for r in meas.itertuples() if r.observable in on]
    val = [(r.mixture, r.observable, r.value, r.uncertainty) for r in meas.itertuples() if r.observable not in on]
    messages, evals = [], []

    def settings_at(x):
        return eff.apply(base.settings, eff.validate({p.name: float(x)}))

    def run(settings, name, plan):
        return predict(case, settings, name, plan, resolution=resolution, jobs=jobs, replicates=replicates)

    def chi2(x):
        pred, res = run(settings_at(x), f"{base.name}+{effect_name}={x:.6g}", plan_of(meas[meas.observable.isin(on)]))
        for st in res.failed:
            messages.append(f"{p.name} = {x:.4g}: run {st.run_id} {st.status} ({st.failure or st.message}); skipped")
        value, n = chi2_of(cal, pred)
        if n < len(cal):
            messages.append(f"{p.name} = {x:.4g}: {len(cal) - n} calibration point(s) without a number; "
                            f"that value counts as infeasible")
        evals.append((float(x), value, n))
        return value

    minimize_scalar(lambda u: chi2(10.0**u), bounds=(math.log10(lo), math.log10(hi)), method="bounded",
                    options={"maxiter": max(3, int(max_evals)), "xatol": 0.01})
    if all(v >= MISSING_PENALTY for _, v, _ in evals):
        raise CalculationFailed(f"no value of {p.name} in {lo:g}..{hi:g} gave a number at every calibration "
                                f"point: {messages[:3]}")
    best = min(evals, key=lambda e: e[1])[0]  # the best value evaluated (the bounded method's answer is one)
    sigma = _curvature_sigma(evals, best)
    new_name = f"{base.name}_{effect_name}"
    path = write_model(case, new_name, description=f"{base.name} + {effect_name} calibrated on {' '.join(on)}",
                       effects={**base.effects, effect_name: {p.name: best}}, contact=base.contact,
                       comments=[f"written by packcli calibrate: {effect_name} fitted on {', '.join(on)} at "
                                 f"resolution {resolution}",
                                 f"{p.name} = {best:.6g} +- {sigma:.2g} {p.unit} ({len(evals)} evaluations)"])
    # before and after on every measured point: calibration and validation sets apart
    before, _ = run(base.settings, base.name, plan_of(meas))
    # the validation runs the model file as written (what a later sweep of it runs), not the optimiser's value
    after, after_run = run(load_model(case, new_name).settings, new_name, plan_of(meas))
    for st in after_run.failed:
        messages.append(f"validation run {st.run_id} {st.status} ({st.failure or st.message}); skipped")
    calm = {o: {"before": m, "after": _metrics(cal, after).get(o)} for o, m in _metrics(cal, before).items()}
    valm = {o: {"before": m, "after": _metrics(val, after).get(o)} for o, m in _metrics(val, before).items()}
    z = {"calibration": {"before": _z_rmse(cal, before), "after": _z_rmse(cal, after)},
         "validation": {"before": _z_rmse(val, before), "after": _z_rmse(val, after)}}
    return Calibration(new_name, effect_name, p.name, p.unit, best, sigma, (lo, hi), evals, calm, valm, str(path),
                       messages, z)


def _curvature_sigma(evals, best):
    """Delta chi^2 = 1 half-width of a parabola (in log10 of the parameter) through the three to
    five evaluations nearest the minimum, turned back into the parameter's unit."""
    ok = [e for e in evals if e[2] > 0 and e[0] > 0 and e[1] < MISSING_PENALTY]
    pts = sorted(ok, key=lambda e: abs(math.log10(e[0] / best)))[:5]
    us = np.array([math.log10(e[0]) for e in pts])
    ys = np.array([e[1] for e in pts])
    if len(set(np.round(us, 6))) < 3:
        return float("nan")
    a, _, _ = np.polyfit(us, ys, 2)
    if a <= 0:
        return float("nan")
    du = math.sqrt(1.0 / a)
    return float(best * (10.0**du - 10.0**-du) / 2)


def format_calibration(c: Calibration) -> str:
    lines = [f"calibrated {c.effect}: {c.parameter} = {c.value:.4g} ± {c.sigma:.2g} {c.unit} "
             f"(bounds {c.bounds[0]:g}..{c.bounds[1]:g}, {len(c.evaluations)} evaluations)",
             f"wrote {c.model_file} (model {c.model})"]
    for title, block in (("calibration", c.calibration), ("validation", c.validation)):
        for obs, m in block.items():
            after = m["after"]
            a = f"{after['rmse']:.2f}" if after else "n/a"
            lines.append(f"  {title:<11} {obs:<11} RMSE before {m['before']['rmse']:.2f}, after {a}  (n={m['before']['n']})")
    for title, zz in c.z_rmse.items():
        lines.append(f"  {title:<11} all points  RMS of residual/sigma before {zz['before']:.2f}, after {zz['after']:.2f}")
    lines += [f"  note: {msg}" for msg in c.messages]
    return "\n".join(lines) + "\n"
