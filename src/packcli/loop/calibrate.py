"""``packcli calibrate``: fit added effects' parameters on chosen observables over real DEM
runs, write the new model file, and predict the other observables — calibration and validation
errors reported apart, never merged.

One effect: a bounded one-dimensional minimisation (scipy's bounded Brent method, few
evaluations: each is a sweep) of chi^2 on the calibration points, weighted by the measurements'
uncertainties (not the evaluation's own replicate scatter, which would reward noisy runs); the
uncertainty is where a parabola through the evaluations near the minimum rises by one (Delta
chi^2 = 1), so it holds the measurement error, not the DEM's replicate noise.

Several effects (issue #14): bounded nonlinear least squares in log space (scipy's
``least_squares``, trust-region reflective) on the same weighted residuals, its Jacobian by
forward differences of JACOBIAN_STEP decades — a step small enough to stay linear and large
enough that the response stands above one run's scatter (a few per cent of an angle is lost in
a heap's sector noise). Each parameter's uncertainty and their correlation come from the
Gauss-Newton covariance (J^T J)^-1 at the solution, the points weighted by their measurement's
and the runs' own errors together and scaled by chi^2 per degree of freedom where that is above
one (_fit_jointly); a pair the calibration observables cannot tell apart shows as a correlation
near +-1, not as two sharp values.

Failed or unsettled runs give no number (with a message); a value that leaves a calibration
point without one counts as infeasible, so it cannot win by having fewer terms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from ..dem.experiments import MEASURED_BY
from ..dem.models import load_model, write_model
from ..dem import RUN_TIMEOUT_S
from ..errors import CalculationFailed, InputError
from ..observables import display
from .predict import plan_of, predict

MISSING_PENALTY = 1e6  # chi^2 added per calibration point without a number


@dataclass
class Fitted:
    """One calibrated parameter: its value, its uncertainty (Delta chi^2 = 1) and the bounds searched."""

    effect: str
    parameter: str
    unit: str
    value: float
    sigma: float
    bounds: tuple


@dataclass
class Calibration:
    model: str  # the new model's name
    fitted: list  # Fitted, one per added effect
    evaluations: list  # (values, one per effect; chi2; n points with a number)
    calibration: dict  # observable -> {before, after} metrics
    validation: dict
    model_file: str
    messages: list = field(default_factory=list)
    z_rmse: dict = field(default_factory=dict)  # set -> {before, after}: RMS of residual/sigma over the set
    correlation: list | None = None  # the fitted parameters' correlation matrix (several effects)

    @property
    def effects(self) -> list:
        return [f.effect for f in self.fitted]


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


def _request(case, model_name, effect_names, on, bounds):
    """The checked calibration request: ([(effect, its parameter, bounds)], base model, measurements)."""
    from ..effects import EFFECTS

    base = load_model(case, model_name)
    if bounds is not None and len(effect_names) > 1:
        raise InputError("--bounds sets one effect's range; with several effects each searches its own default "
                         "(probe/30 to 10 x probe, inside its physical range)", field="--bounds")
    fitted = []
    for name in effect_names:
        if name not in EFFECTS:
            raise InputError(f"unknown effect {name!r} (known: {', '.join(EFFECTS)})", field="--add")
        eff = EFFECTS[name]
        if len(eff.parameters) != 1:
            raise InputError(f"{name} has {len(eff.parameters)} parameters; calibrate fits one per effect",
                             field="--add")
        p = eff.parameters[0]
        if p.integer:
            raise InputError(f"{name}'s {p.name} is a count, not a continuous parameter: compare models with "
                             "each count instead", field="--add")
        if name in base.effects:
            raise InputError(f"{base.name} already has {name}", field="--add")
        # search in log space between probe/30 and 10 x probe (within the physical range): a parameter
        # such as a cohesion energy density spans decades, and the bounded method then needs few runs
        lo, hi = bounds or (max(p.lo, p.probe / 30.0), min(p.hi, 10 * p.probe))
        if not (p.lo <= lo < hi <= p.hi and lo > 0):
            raise InputError(f"bounds must be positive and lie in the physical range {p.lo:g}..{p.hi:g}",
                             field="--bounds")
        fitted.append((eff, p, (lo, hi)))
    meas = case.measurements
    meas = meas[(meas.outcome.astype(str) == "") & meas.observable.isin(list(MEASURED_BY))]
    for o in on:
        if o not in set(meas.observable):
            raise InputError(f"no measured {o} to calibrate on (measured: {', '.join(sorted(set(meas.observable)))})",
                             field="--on")
    n_cal = int(meas.observable.isin(on).sum())
    if n_cal < len(fitted):
        raise InputError(f"{len(fitted)} effects need at least {len(fitted)} calibration points; the measured "
                         f"{', '.join(on)} give {n_cal}", field="--on")
    return fitted, base, meas


JACOBIAN_STEP = 0.15  # decades: the joint fit's finite-difference step (x1.41; see the module docstring)


def calibrate(case, model_name, effect_names, on, *, resolution="quick", jobs=1, bounds=None, max_evals=None,
              replicates=None, timeout_s=RUN_TIMEOUT_S):
    """Fit the parameters of ``effect_names`` (one or several effects, one parameter each) on the
    measured ``on`` observables; max_evals: DEM sweeps for the fit (default 8 for one effect,
    4 per effect and one more for several)."""
    on = list(on)
    effect_names = [effect_names] if isinstance(effect_names, str) else list(effect_names)
    fitted, base, meas = _request(case, model_name, effect_names, on, bounds)
    max_evals = int(max_evals or (8 if len(fitted) == 1 else 4 * len(fitted) + 1))
    if len(fitted) > 1:
        max_evals = max(max_evals, len(fitted) + 2)  # a point, its Jacobian and one step at least
    cal = [(r.mixture, r.observable, r.value, r.uncertainty) for r in meas.itertuples() if r.observable in on]
    val = [(r.mixture, r.observable, r.value, r.uncertainty) for r in meas.itertuples() if r.observable not in on]
    messages, evals = [], []
    names = [p.name for _, p, _ in fitted]

    def settings_at(xs):
        s = base.settings
        for (eff, p, _), x in zip(fitted, xs):
            s = eff.apply(s, eff.validate({p.name: float(x)}))
        return s

    def run(settings, name, plan):
        return predict(case, settings, name, plan, resolution=resolution, jobs=jobs, replicates=replicates,
                       timeout_s=timeout_s)

    def evaluate(xs):
        """The calibration points' predictions at parameter values xs (one per effect), recorded."""
        label = "+".join(f"{eff.name}={x:.6g}" for (eff, _, _), x in zip(fitted, xs))
        pred, res = run(settings_at(xs), f"{base.name}+{label}", plan_of(meas[meas.observable.isin(on)]))
        at = ", ".join(f"{n} = {x:.4g}" for n, x in zip(names, xs))
        for st in res.failed:
            messages.append(f"{at}: run {st.run_id} {st.status} ({st.failure or st.message}); skipped")
        value, n = chi2_of(cal, pred)
        if n < len(cal):
            messages.append(f"{at}: {len(cal) - n} calibration point(s) without a number; that value counts as "
                            f"infeasible")
        evals.append((tuple(float(x) for x in xs), value, n))
        return pred

    if len(fitted) == 1:
        (lo, hi), = [b for _, _, b in fitted]
        minimize_scalar(lambda u: chi2_of(cal, evaluate([10.0**u]))[0], bounds=(math.log10(lo), math.log10(hi)),
                        method="bounded", options={"maxiter": max(3, max_evals), "xatol": 0.01})
        correlation = None
    else:
        joint_sigmas, correlation = _fit_jointly(fitted, cal, evaluate, evals, max_evals, messages)
    if all(v >= MISSING_PENALTY for _, v, _ in evals):
        raise CalculationFailed(f"no value of {', '.join(names)} in the bounds gave a number at every calibration "
                                f"point: {messages[:3]}")
    best = min(evals, key=lambda e: e[1])[0]  # the best values evaluated (the optimiser's answer is one)
    sigmas = [_curvature_sigma([(e[0][0], e[1], e[2]) for e in evals], best[0])] if len(fitted) == 1 else \
        joint_sigmas
    results = [Fitted(eff.name, p.name, p.unit, x, sg, b) for (eff, p, b), x, sg in zip(fitted, best, sigmas)]
    new_name = f"{base.name}_{'_'.join(effect_names)}"
    path = write_model(case, new_name, description=f"{base.name} + {' + '.join(effect_names)} calibrated on "
                       f"{' '.join(on)}",
                       effects={**base.effects, **{f.effect: {f.parameter: f.value} for f in results}},
                       contact=base.contact, pour=base.pour,
                       comments=[f"written by packcli calibrate: {', '.join(effect_names)} fitted on {', '.join(on)} "
                                 f"at resolution {resolution} ({len(evals)} evaluations)"]
                       + [f"{f.parameter} = {f.value:.6g} +- {f.sigma:.2g} {f.unit}" for f in results]
                       + ([f"correlation {names[0]} ~ {names[1]}: {correlation[0][1]:+.2f}"]
                          if correlation and len(names) == 2 else []))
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
    return Calibration(new_name, results, evals, calm, valm, str(path), messages, z, correlation)


class _Budget(Exception):
    """The joint fit spent its DEM sweeps."""


FEASIBLE_TRIES = 2  # how often a start without a number somewhere moves halfway to the weak bounds


def _fit_jointly(fitted, cal, evaluate, evals, max_evals, messages) -> tuple[list, list]:
    """Bounded least squares in u = log10(parameter) on the weighted residuals (measured -
    predicted) / sigma of the calibration points. It starts in the middle of the log-space box
    (the bounds' geometric means) and, where a calibration point gives no number there (a heap
    that does not settle, a funnel that arches), moves halfway towards the lower bounds, where
    the effects are weakest, at most FEASIBLE_TRIES times. The Jacobian by forward differences of
    JACOBIAN_STEP decades (backwards at an upper bound, or where the forward step leaves a point
    without a number; a point without one on either side gets no slope). Stops when it converges
    or has spent ``max_evals`` sweeps (the best evaluated values are the answer either way).
    Returns (each parameter's sigma, the correlation matrix as nested lists) from the Gauss-Newton
    covariance at the best values, each point weighted by its measurement's sigma and the
    prediction's own error (replicates and within-run) in quadrature: the objective leaves the
    runs' noise out (a noisy evaluation must not score better), the uncertainty must not — a
    heap's sector scatter of a few degrees is what limits how well two effects are told apart —
    and scaled by chi^2 per degree of freedom where that is above one. A Jacobian by differences
    of single noisy runs still overstates how sensitive the points are (the runs' scatter adds to
    each difference): without replicates these uncertainties are lower bounds."""
    lo = np.array([math.log10(b[0]) for _, _, b in fitted])
    hi = np.array([math.log10(b[1]) for _, _, b in fitted])
    seen, jacobians = {}, {}  # residuals and Jacobians by the point (u) they were evaluated at
    model_se = {}  # the predictions' own errors there
    missing_value = math.sqrt(MISSING_PENALTY)  # a point without a number: chi^2 counts MISSING_PENALTY

    def residuals(u):
        key = tuple(np.round(u, 9))
        if key not in seen:
            if len(evals) >= max_evals:
                raise _Budget
            pred = evaluate(10.0 ** np.asarray(u))
            seen[key] = np.array([(m - pred[(mix, o)][0]) / s if (mix, o) in pred else missing_value
                                  for mix, o, m, s in cal])
            model_se[key] = np.array([pred[(mix, o)][1] if (mix, o) in pred else math.nan for mix, o, _, _ in cal])
        return seen[key]

    def has_number(f):
        return f != missing_value

    def jacobian(u):
        f0, cols = residuals(u), []
        for i in range(len(u)):
            col = np.zeros_like(f0)
            todo = has_number(f0)
            for h in ((JACOBIAN_STEP, -JACOBIAN_STEP) if u[i] + JACOBIAN_STEP <= hi[i] else (-JACOBIAN_STEP,)):
                if not todo.any() or u[i] + h < lo[i] - 1e-12:
                    break
                du = np.array(u, float)
                du[i] += h
                f = residuals(du)
                ok = todo & has_number(f)
                col[ok] = (f[ok] - f0[ok]) / h
                todo &= ~ok
            cols.append(col)
        jacobians[tuple(u)] = np.column_stack(cols)
        return jacobians[tuple(u)]

    u0 = (lo + hi) / 2
    try:
        for _ in range(FEASIBLE_TRIES):
            if has_number(residuals(u0)).all():
                break
            u0 = (u0 + lo) / 2
            messages.append("the joint fit's start gave no number at some calibration point; it starts weaker, at "
                            + ", ".join(f"{p.name} = {10**x:.3g}" for (_, p, _), x in zip(fitted, u0)))
        least_squares(residuals, u0, jac=jacobian, bounds=(lo, hi), method="trf", x_scale=1.0,
                      xtol=1e-3, ftol=1e-3, max_nfev=max_evals)
    except _Budget:
        messages.append(f"the joint fit spent its {max_evals} sweeps before converging; the best values "
                        f"evaluated are the answer (--max-evals for more)")
    best_u = np.log10(min(evals, key=lambda e: e[1])[0])
    n = len(fitted)
    nan = ([math.nan] * n, np.full((n, n), math.nan).tolist())
    if not jacobians:
        messages.append("no Jacobian was measured: uncertainties not known")
        return nan
    # the Jacobian measured nearest the best values (the best is often where the fit ended; a
    # difference step that happened to score better by the runs' scatter is within a step of it)
    at = min(jacobians, key=lambda k: float(np.sum((np.array(k) - best_u) ** 2)))
    sigma = np.array([c[3] for c in cal], float)
    se = np.nan_to_num(model_se[tuple(np.round(at, 9))], nan=0.0)
    total = sigma / np.hypot(sigma, se)
    J = jacobians[at] * total[:, None]  # in units of the total sigma
    cov = np.linalg.pinv(J.T @ J)
    # a fit that misses its points by more than their errors say (chi^2 per degree of freedom
    # above one) has errors larger than stated: the covariance is scaled by it, as scipy's
    # curve_fit does with absolute_sigma=False (Press et al., Numerical Recipes, 3rd ed., 15.6)
    f = seen[tuple(np.round(at, 9))]
    ok = has_number(f)
    dof = int(ok.sum()) - n
    if dof > 0:
        reduced = float(np.sum((f[ok] * total[ok]) ** 2)) / dof
        if reduced > 1:
            cov = cov * reduced
            messages.append(f"the best fit misses the calibration points by chi^2/dof = {reduced:.1f} (with the "
                            f"runs' own errors): the uncertainties are scaled by its square root; replicates "
                            f"(--replicates) would narrow them")
    else:
        messages.append("as many parameters as calibration points with a number: no degree of freedom left "
                        "to check the uncertainties against")
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    if np.linalg.matrix_rank(J.T @ J) < n or not np.all(sd > 0):
        messages.append("the calibration observables do not tell the effects apart (singular Jacobian): "
                        "uncertainties not known")
        return nan
    corr = cov / np.outer(sd, sd)
    x = 10.0**best_u
    return [float(xi * (10.0**s - 10.0**-s) / 2) for xi, s in zip(x, sd)], corr.tolist()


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
    lines = [f"calibrated {f.effect}: {f.parameter} = {f.value:.4g} ± {f.sigma:.2g} {f.unit} "
             f"(bounds {f.bounds[0]:g}..{f.bounds[1]:g})" for f in c.fitted]
    if c.correlation is not None:
        for i, j in ((i, j) for i in range(len(c.fitted)) for j in range(i + 1, len(c.fitted))):
            lines.append(f"  correlation {c.fitted[i].parameter} ({c.fitted[i].effect}) ~ {c.fitted[j].parameter} "
                         f"({c.fitted[j].effect}): {c.correlation[i][j]:+.2f}")
    lines.append(f"{len(c.evaluations)} evaluations; wrote {c.model_file} (model {c.model})")
    for title, block in (("calibration", c.calibration), ("validation", c.validation)):
        for obs, m in block.items():
            after = m["after"]
            a = f"{after['rmse']:.2f}" if after else "n/a"
            n = m["before"]["n"] if not after or after["n"] == m["before"]["n"] else \
                f"{m['before']['n']} before, {after['n']} after"  # a heap that formed only with the effect
            lines.append(f"  {title:<11} {obs:<11} RMSE before {m['before']['rmse']:.2f}, after {a}  (n={n})")
    for title, zz in c.z_rmse.items():
        if math.isnan(zz["before"]) and math.isnan(zz["after"]):
            continue  # no point in that set
        lines.append(f"  {title:<11} all points  RMS of residual/sigma before {zz['before']:.2f}, after {zz['after']:.2f}")
    lines += [f"  note: {msg}" for msg in c.messages]
    return "\n".join(lines) + "\n"
