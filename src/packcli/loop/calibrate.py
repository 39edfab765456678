"""``packcli calibrate``: fit added effects' parameters on chosen observables over real DEM
runs, write the new model file, and predict the other observables — calibration and validation
errors reported apart, never merged.

One effect: a bounded one-dimensional minimisation (scipy's bounded Brent method, few
evaluations: each is a sweep) of chi^2 on the calibration points, weighted by the measurements'
uncertainties (not the evaluation's own replicate scatter, which would reward noisy runs); the
uncertainty is where a parabola through the evaluations near the minimum rises by one (Delta
chi^2 = 1), so it holds the measurement error, not the DEM's replicate noise.

Several effects (issue #14): bounded least squares in log space on the same weighted residuals,
on a response surface through all the sweeps run (a plane, then a quadratic, weighted towards
the current point; Surface) rather than on single sweeps, each next sweep where the surface has
its lowest chi^2 within a trust region (fit_jointly). A DEM sweep scatters: scipy's
least_squares on forward differences of single sweeps took and refused its steps by that
scatter and answered with the luckiest sweep; on a noisy stand-in of the pair twin (a heap's
run scatter 1.5 of its measurement's sigma, a bed's 0.75) it found both strengths within 30 % on
4 of 24 draws, the surface on 21 at the same 20 sweeps (benchmarks/joint_fit_noise.py,
docs/results/joint-fit-noise.csv; tests/test_loop_rules.py asserts 5 of 6 draws). Where
the surface's minimum is a sweep already run and the sweeps scatter about it, the next sweep
goes along the direction the fit knows least, so the scatter averages down where it matters.
Forward differences of JACOBIAN_STEP decades start it — a step small enough to stay linear and
large enough that the response stands above one run's scatter. Each parameter's uncertainty and
their correlation come from the Gauss-Newton covariance (J^T J)^-1 at the answer with the
surface's slopes, the points weighted by their measurement's and the runs' own errors together
and scaled by chi^2 per degree of freedom where that is above one; a pair the calibration
observables cannot tell apart shows as a correlation near +-1, not as two sharp values.

Failed or unsettled runs give no number (with a message); a value that leaves a calibration
point without one counts as infeasible, so it cannot win by having fewer terms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from ..dem.experiments import MEASURED_BY
from ..dem.models import load_model, write_model
from ..dem import RUN_TIMEOUT_S
from ..errors import CalculationFailed, InputError
from ..observables import display
from ..dem.cost import makespan
from ..dem.sweep import DryRun
from .predict import plan_of, predict, queue_requests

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
    """The checked calibration request: the observables and the effect names as lists (one name
    or several), [(effect, its parameter, bounds)], the base model and the measurements."""
    from ..effects import effect

    on = list(on)
    effect_names = [effect_names] if isinstance(effect_names, str) else list(effect_names)
    base = load_model(case, model_name)
    if bounds is not None and len(effect_names) > 1:
        raise InputError("--bounds sets one effect's range; with several effects each searches its own default "
                         "(probe/30 to 10 x probe, inside its physical range)", field="--bounds")
    fitted = []
    for name in effect_names:
        eff = effect(name, field="--add")
        p = eff.parameters[0]
        if p.integer:
            raise InputError(f"{name}'s {p.name} is a count, not a continuous parameter: compare models with "
                             "each count instead", field="--add")
        if len(eff.parameters) != 1:
            raise InputError(f"{name} has {len(eff.parameters)} parameters; calibrate fits one per effect",
                             field="--add")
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
    return on, effect_names, fitted, base, meas


JACOBIAN_STEP = 0.15  # decades: the joint fit's finite-difference step (x1.41; see the module docstring)
# where scipy's bounded Brent method (minimize_scalar, method="bounded") makes its first evaluation:
# the golden-section point of the interval, here in log10 of the parameter
GOLDEN_SECTION = 0.5 * (3.0 - math.sqrt(5.0))


def evaluations_allowed(fitted, max_evals) -> int:
    """The most DEM sweeps the fit spends (max_evals, or the default for this many effects)."""
    n = int(max_evals or (8 if len(fitted) == 1 else 4 * len(fitted) + 1))
    return max(n, len(fitted) + 2) if len(fitted) > 1 else n  # a point, its Jacobian and one step at least


def settings_at(base, fitted, xs):
    """The base model's settings with each fitted effect at its value in ``xs``."""
    s = base.settings
    for (eff, p, _), x in zip(fitted, xs):
        s = eff.apply(s, eff.validate({p.name: float(x)}))
    return s


def evaluation_name(base, fitted, xs) -> str:
    """The model name an evaluation's sweep runs under (its folder of runs)."""
    return base.name + "+" + "+".join(f"{eff.name}={x:.6g}" for (eff, _, _), x in zip(fitted, xs))


def calibrated_name(base, effect_names) -> str:
    return f"{base.name}_{'_'.join(effect_names)}"


def first_values(bounds) -> list:
    """The values of the fit's first sweep, one per (low, high) of ``bounds``: the bounded Brent
    method's first point in log space (one effect), the middle of the log-space box (several:
    fit_jointly starts there)."""
    los = [math.log10(b[0]) for b in bounds]
    his = [math.log10(b[1]) for b in bounds]
    if len(bounds) == 1:
        return [10.0 ** (los[0] + GOLDEN_SECTION * (his[0] - los[0]))]
    return [10.0 ** ((lo + hi) / 2) for lo, hi in zip(los, his)]


@dataclass
class CalibrationPlan:
    """What a calibration will run and cost, before it runs: its first sweep exactly, the others
    priced as that one's runs (their values depend on what it measures), then the model's own
    sweep of every measured point and the calibrated model's of the points not calibrated on
    (those it is calibrated on are the best evaluation's, taken from it), at the first values as
    a stand-in for the fitted ones."""

    evaluations: int  # the most sweeps the fit spends
    first_values: dict  # "effect.parameter" -> the first sweep's value
    first: object  # DryRun of the first sweep (the calibration points)
    before: object  # DryRun of the model itself on every measured point
    validation: object  # DryRun of the calibrated model on the other measured points

    @property
    def evaluation_s(self) -> float | None:
        """One evaluation's forecast: the first sweep's runs, cached or not."""
        f = self.first
        return None if f.probe is None else makespan([r.wall_s for r in f.forecasts], f.jobs)

    @property
    def wall_s(self) -> float | None:
        """The whole calibration: the first sweep as it stands (what is cached costs nothing), the
        other evaluations at the first's price, then the two sweeps over the measured points."""
        parts = [self.first.wall_s, self.evaluation_s, self.before.wall_s, self.validation.wall_s]
        if any(x is None for x in parts):
            return None
        return parts[0] + (self.evaluations - 1) * parts[1] + parts[2] + parts[3]


def calibrate_dry_run(case, model_name, effect_names, on, *, resolution="quick", jobs=1, bounds=None, max_evals=None,
                      replicates=None, timeout_s=RUN_TIMEOUT_S) -> CalibrationPlan:
    """Price a calibration before anything runs (dem/sweep.py dry_run_queue; nothing is written)."""
    from ..dem.sweep import dry_run_queue

    on, effect_names, fitted, base, meas = _request(case, model_name, effect_names, on, bounds)
    xs = first_values([b for _, _, b in fitted])
    at_first = settings_at(base, fitted, xs)
    kw = dict(resolution=resolution, replicates=replicates, jobs=jobs, timeout_s=timeout_s)
    calibrated, others = meas[meas.observable.isin(on)], meas[~meas.observable.isin(on)]
    first = dry_run_queue(case, queue_requests(case, [(at_first, evaluation_name(base, fitted, xs),
                                                        plan_of(calibrated))]), **kw)
    before = dry_run_queue(case, queue_requests(case, [(base.settings, base.name, plan_of(meas))]), **kw)
    validation = (dry_run_queue(case, queue_requests(case, [(at_first, calibrated_name(base, effect_names),
                                                              plan_of(others))]), **kw)
                  if not others.empty else DryRun(first.folder, [], None, set(), first.probe, first.probe_error,
                                                  int(jobs)))
    return CalibrationPlan(evaluations_allowed(fitted, max_evals),
                           {f"{eff.name}.{p.name}": x for (eff, p, _), x in zip(fitted, xs)}, first, before,
                           validation)


def calibrate(case, model_name, effect_names, on, *, resolution="quick", jobs=1, bounds=None, max_evals=None,
              replicates=None, timeout_s=RUN_TIMEOUT_S):
    """Fit the parameters of ``effect_names`` (one or several effects, one parameter each) on the
    measured ``on`` observables; max_evals: DEM sweeps for the fit (default 8 for one effect,
    4 per effect and one more for several)."""
    on, effect_names, fitted, base, meas = _request(case, model_name, effect_names, on, bounds)
    max_evals = evaluations_allowed(fitted, max_evals)
    cal = [(r.mixture, r.observable, r.value, r.uncertainty) for r in meas.itertuples() if r.observable in on]
    val = [(r.mixture, r.observable, r.value, r.uncertainty) for r in meas.itertuples() if r.observable not in on]
    messages, evals = [], []
    names = [p.name for _, p, _ in fitted]

    def run(settings, name, plan):
        return predict(case, settings, name, plan, resolution=resolution, jobs=jobs, replicates=replicates,
                       timeout_s=timeout_s)

    def evaluate(xs):
        """The calibration points' predictions at parameter values xs (one per effect), recorded."""
        pred, res = run(settings_at(base, fitted, xs), evaluation_name(base, fitted, xs),
                        plan_of(meas[meas.observable.isin(on)]))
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
        joint_best, joint_sigmas, correlation = fit_jointly([b for _, _, b in fitted], names, cal, evaluate, evals,
                                                            max_evals, messages)
    if all(v >= MISSING_PENALTY for _, v, _ in evals):
        raise CalculationFailed(f"no value of {', '.join(names)} in the bounds gave a number at every calibration "
                                f"point: {messages[:3]}")
    if len(fitted) == 1:  # the best value evaluated (the optimiser's answer is one)
        best = min(evals, key=lambda e: e[1])[0]
        open_bound = unbracketed_side([(e[0][0], e[1]) for e in evals])
        if open_bound is None:
            sigmas = [_curvature_sigma([(e[0][0], e[1], e[2]) for e in evals], best[0])]
        else:  # a parabola through one flank is no interval about a minimum
            sigmas = [float("nan")]
            messages.append(_unbracketed_message(fitted[0][1], best[0], open_bound, (lo, hi)))
    else:  # the sweep the joint fit's surface rates best, not the luckiest single sweep
        best, sigmas = joint_best, joint_sigmas
    results = [Fitted(eff.name, p.name, p.unit, x, sg, b) for (eff, p, b), x, sg in zip(fitted, best, sigmas)]
    new_name = calibrated_name(base, effect_names)
    path = write_model(case, new_name, description=f"{base.name} + {' + '.join(effect_names)} calibrated on "
                       f"{' '.join(on)}",
                       effects={**base.effects, **{f.effect: {f.parameter: f.value} for f in results}},
                       contact=base.contact, pour=base.pour,
                       comments=[f"written by packcli calibrate: {', '.join(effect_names)} fitted on {', '.join(on)} "
                                 f"at resolution {resolution} ({len(evals)} evaluations)"]
                       + [f"{f.parameter} = {f.value:.6g} {_plus_minus(f.sigma, '+-')}{f.unit}" for f in results]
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
TRUST_START = 0.5  # decades: how far the first step may reach in each log parameter
TRUST_MIN = JACOBIAN_STEP / 4  # the reach after refused steps below which the fit stops
STEP_DONE = 0.01  # decades (x1.023): a proposal this close to a point already run ends the fit
SCATTER_SETTLED = 0.3  # the sweeps' RMS scatter about the surface, in measurement sigmas, under which a
# surface minimum at a sweep already run ends the fit; above it, more sweeps still average the scatter down


class Surface:
    """Each calibration point's weighted residual near a centre c as a least-squares surface in
    d = u - c over the sweeps run: a plane, or a quadratic once the sweeps near c determine one
    (two more than its coefficients, spread a difference step in every direction). The weights
    exp(-|d|^2 / 2 b^2) with the bandwidth b the distance of the (coefficients + 2)-th nearest
    sweep, at least two difference steps: a few more sweeps count than the surface has
    coefficients, and their scatter averages out; the nearest count most, and the surface follows
    the responses' bends where the sweeps crowd. ``scatter`` is the sweeps' RMS scatter about it
    in the measurements' sigmas (0 where it has no degree of freedom left). A point's surface
    leaves out the sweeps where that point had no number. ``spanned`` is False where the sweeps near c do not span
    every direction (their weighted RMS spread in the least-spread one under a quarter step):
    ``direction`` is then the one to run a sweep along."""

    def __init__(self, c, seen: dict, has_number):
        self.c = np.asarray(c, float)
        n = len(self.c)
        keys = list(seen)
        U = np.array(keys, float)
        F = np.array([seen[k] for k in keys])
        full = np.all(has_number(F), axis=1)
        D = U - self.c
        dist = np.sqrt(np.sum(D**2, axis=1))
        self.quadratic = False
        for quadratic in (True, False):
            q = 1 + n + (n * (n + 1) // 2 if quadratic else 0)
            if full.sum() < (q + 2 if quadratic else n + 1):
                continue
            near = np.sort(dist[full])
            b = max(2 * JACOBIAN_STEP, float(near[min(len(near), q + 2) - 1]))
            w = np.exp(-(dist / b) ** 2 / 2)
            wf = w[full]
            centred = (D[full] - np.average(D[full], axis=0, weights=wf)) * np.sqrt(wf)[:, None]
            _, sv, vt = np.linalg.svd(centred, full_matrices=False)
            spread = sv[-1] / math.sqrt(wf.sum()) if len(sv) == n else 0.0
            if spread < (JACOBIAN_STEP if quadratic else JACOBIAN_STEP / 4):
                self.direction = vt[-1] if len(sv) == n else np.eye(n)[0]
                if quadratic:
                    continue  # too narrow for a quadratic: try a plane
                self.spanned = False
                return
            self.quadratic, self.bandwidth = quadratic, b
            break
        else:
            self.spanned, self.direction = False, None  # too few sweeps for a plane: differences
            return
        self.spanned = True
        self.coef = np.full((F.shape[1], len(self.features(np.zeros(n)))), np.nan)
        sq, dof = 0.0, 0.0  # the sweeps' weighted squared scatter about the surface, its degrees of freedom
        for j in range(F.shape[1]):
            rows = has_number(F[:, j])
            if rows.sum() < self.coef.shape[1]:
                continue
            A = np.array([self.features(d) for d in D[rows]]) * np.sqrt(w[rows])[:, None]
            y = F[rows, j] * np.sqrt(w[rows])
            beta, _, rank, _ = np.linalg.lstsq(A, y, rcond=None)
            if rank == self.coef.shape[1]:
                self.coef[j] = beta
                # Kish's effective count of weighted sweeps, less the coefficients fitted
                n_eff = w[rows].sum() ** 2 / np.sum(w[rows] ** 2)
                sq += float(np.sum((y - A @ beta) ** 2)) / w[rows].sum() * n_eff
                dof += max(n_eff - self.coef.shape[1], 0.0)
        # in the residuals' units (the measurements' sigmas): 0 where the surface passes through the
        # sweeps (too few to tell, or no scatter), about the runs' scatter over sigma where they scatter
        self.scatter = math.sqrt(sq / dof) if dof > 0.5 else 0.0

    def features(self, d):
        d = np.asarray(d, float)
        out = [1.0, *d]
        if self.quadratic:
            out += [d[i] * d[k] for i in range(len(d)) for k in range(i, len(d))]
        return np.array(out)

    def level(self, u):
        return self.coef @ self.features(np.asarray(u, float) - self.c)

    def slopes(self, u):
        """d level / d u at u, one row per point."""
        d = np.asarray(u, float) - self.c
        n = len(d)
        J = self.coef[:, 1:1 + n].copy()
        if self.quadratic:
            k = 1 + n
            for i in range(n):
                for m in range(i, n):
                    J[:, i] += self.coef[:, k] * d[m]
                    J[:, m] += self.coef[:, k] * d[i]
                    k += 1
        return J

    def chi2(self, u):
        lv = self.level(u)
        return float(np.sum(np.square(lv[~np.isnan(lv)])))

    def minimum(self, lower, upper):
        """The surface's lowest chi^2 in the box lower..upper (absolute u)."""
        from scipy.optimize import lsq_linear, minimize

        ok = ~np.isnan(self.coef).any(axis=1)
        J0, f0 = self.slopes(self.c)[ok], self.level(self.c)[ok]
        lin = np.clip(lsq_linear(J0, -f0, bounds=(lower - self.c - 1e-12, upper - self.c + 1e-12)).x + self.c,
                      lower, upper) if ok.any() else self.c.copy()
        if not self.quadratic:
            return lin

        def fun(u):
            lv, J = self.level(u)[ok], self.slopes(u)[ok]
            return float(lv @ lv), 2.0 * J.T @ lv

        best = min((minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=list(zip(lower, upper))).x
                    for x0 in (self.c, lin)), key=self.chi2)
        return best


def fit_jointly(bounds, names, cal, evaluate, evals: list, max_evals: int, messages: list) -> tuple[list, list, list]:
    """Bounded least squares in u = log10(parameter) on the weighted residuals (measured -
    predicted) / sigma of the calibration points, on a response surface fitted to all the
    sweeps run rather than on single sweeps: where each evaluation is a DEM run with its own
    scatter, a step judged by one run is taken or refused by the scatter and the best single run
    is a lucky draw (scipy's least_squares with forward differences did both, measured on the
    pair twin and on a noisy stand-in, benchmarks/joint_fit_noise.py). ``bounds``: one (low,
    high) per parameter, both positive; ``names`` theirs, for messages; ``cal``: (mixture,
    observable, measured, sigma) points; ``evaluate(values)`` runs one sweep and returns
    (mixture, observable) -> (prediction, its own error), appending to ``evals``, whose length
    is what ``max_evals`` counts.

    It starts in the middle of the log-space box (the bounds' geometric means) and, where a
    calibration point gives no number there (a heap that does not settle, a funnel that arches),
    moves halfway towards the lower bounds, where the effects are weakest, at most FEASIBLE_TRIES
    times; then forward differences of JACOBIAN_STEP decades (backwards at an upper bound, or
    where the forward step leaves a point without a number). Each next sweep runs where the
    surface around the current point c (Surface: a plane, a quadratic once the sweeps allow)
    has its lowest chi^2 within the trust region (TRUST_START decades of c at first, doubled
    after a step that used it all), and c moves there; a sweep along the least-spread direction
    where the sweeps near c do not span every one. A point without a number at some calibration
    point is not moved to (the reach halves). Where the surface's minimum is a sweep already run
    (within STEP_DONE decades) it stops if the sweeps lie on the surface (scatter under
    SCATTER_SETTLED sigmas), and otherwise runs the next along the direction the surface's slopes
    determine least, about one sigma of the scatter away; it stops too when the reach falls under
    TRUST_MIN or it has spent ``max_evals`` sweeps. The answer is the sweep run, near c, where the
    last surface's chi^2 is lowest.

    Returns (the values, each parameter's sigma, the correlation matrix as nested lists), the
    last two from the Gauss-Newton covariance at the answer with the surface's slopes, each point
    weighted by its measurement's sigma and the prediction's own error (replicates and
    within-run) in quadrature: the objective leaves the runs' noise out (a noisy evaluation must
    not score better), the uncertainty must not — a heap's sector scatter of a few degrees is
    what limits how well two effects are told apart — and scaled by the surface's chi^2 per
    degree of freedom where that is above one. Slopes fitted to few noisy sweeps still overstate
    how sensitive the points are: without replicates these uncertainties are lower bounds."""
    n = len(bounds)
    lo = np.array([math.log10(b[0]) for b in bounds])
    hi = np.array([math.log10(b[1]) for b in bounds])
    seen, model_se = {}, {}  # by the point (u) evaluated: residuals, the predictions' own errors
    missing_value = math.sqrt(MISSING_PENALTY)  # a point without a number: chi^2 counts MISSING_PENALTY

    def key(u):
        return tuple(np.round(np.asarray(u, float), 9))

    def residuals(u):
        k = key(u)
        if k not in seen:
            if len(evals) >= max_evals:
                raise _Budget
            pred = evaluate(10.0 ** np.asarray(u, float))
            seen[k] = np.array([(m - pred[(mix, o)][0]) / s if (mix, o) in pred else missing_value
                                for mix, o, m, s in cal])
            model_se[k] = np.array([pred[(mix, o)][1] if (mix, o) in pred else math.nan for mix, o, _, _ in cal])
        return seen[k]

    def has_number(f):
        return np.asarray(f) != missing_value

    def feasible(k):
        return bool(has_number(seen[k]).all())

    def differences(u) -> bool:
        """Forward differences at u; False if every one had been run already."""
        f0, before = residuals(u), len(seen)
        for i in range(n):
            todo = has_number(f0)
            for h in ((JACOBIAN_STEP, -JACOBIAN_STEP) if u[i] + JACOBIAN_STEP <= hi[i] else (-JACOBIAN_STEP,)):
                if not todo.any() or u[i] + h < lo[i] - 1e-12:
                    break
                du = np.array(u, float)
                du[i] += h
                todo &= ~has_number(residuals(du))
        return len(seen) > before

    def answer(c):
        """Of the sweeps with a number everywhere within the bandwidth of c, the one lowest in
        chi^2 on c's surface, and the surface about it (c itself where no surface is known)."""
        s = Surface(c, seen, has_number)
        ks = [k for k in seen if feasible(k)]
        if not s.spanned or not ks:
            return np.asarray(c, float), s
        near = [k for k in ks if np.linalg.norm(np.array(k) - c) <= s.bandwidth] or ks
        best = np.array(min(near, key=s.chi2))
        return best, Surface(best, seen, has_number)

    def run_new(candidates) -> bool:
        """Run the first of the candidate points (clipped to the box) not run yet; False if all were."""
        for u in candidates:
            u = np.clip(u, lo, hi)
            if key(u) not in seen:
                residuals(u)
                return True
        return False

    def least_known(s, c):
        """The direction in u the surface's slopes at c determine least (the smallest eigenvalue
        of J^T J) and how far one sigma of the sweeps' scatter reaches along it."""
        J = s.slopes(c)
        J = J[~np.isnan(J).any(axis=1)]
        lam, vec = np.linalg.eigh(J.T @ J)
        return vec[:, 0], float(s.scatter / math.sqrt(max(lam[0], 1e-12)))

    c = np.log10(first_values(bounds))
    refused = 0
    try:
        for _ in range(FEASIBLE_TRIES):
            if has_number(residuals(c)).all():
                break
            c = (c + lo) / 2
            messages.append("the joint fit's start gave no number at some calibration point; it starts weaker, at "
                            + ", ".join(f"{name} = {10**x:.3g}" for name, x in zip(names, c)))
        reach, explored = TRUST_START, 0
        while reach >= TRUST_MIN:
            s = Surface(c, seen, has_number)
            if not s.spanned and s.direction is None:
                if not differences(c):
                    break  # no plane from the differences either (points without a number there)
                continue
            if not s.spanned:  # a sweep along the direction the sweeps near c leave open
                if not run_new([c + sign * 2 * JACOBIAN_STEP * s.direction for sign in (1, -1)]):
                    break
                continue
            u = s.minimum(np.maximum(lo, c - reach), np.minimum(hi, c + reach))
            if min(np.max(np.abs(np.array(k) - u)) for k in seen) < STEP_DONE:
                if s.scatter < SCATTER_SETTLED:
                    break  # the surface's minimum is a sweep already run, and the sweeps lie on it: converged
                # the sweeps scatter about the surface: one more along the direction the fit knows least,
                # about its one-sigma reach away (two steps at least, the trust region's at most), either side
                v, extent = least_known(s, c)
                d = min(max(extent, 2 * JACOBIAN_STEP), reach)
                explored += 1
                if not run_new([c + sign * d * v for sign in ((1, -1) if explored % 2 else (-1, 1))]):
                    break
                continue
            step = float(np.max(np.abs(u - c)))
            if not has_number(residuals(u)).all():
                refused += 1
                reach = step / 2
                continue
            if step > 0.9 * reach:
                reach = min(2 * reach, float(np.max(hi - lo)))
            c = u
    except _Budget:
        # a surface through few noisy sweeps is sharper than the truth allows: on a stand-in of the
        # pair twin the stated 99 % region held the truth on 46 % of 48 draws at 4 sweeps, 83 % at
        # 9, 98 % at 20 (benchmarks/joint_fit_noise.py, docs/results/joint-fit-noise.csv)
        messages.append(f"the joint fit spent its {max_evals} sweeps before converging; the best point on its "
                        f"surface so far is the answer, and its uncertainties are those of a surface through "
                        f"{max_evals} sweeps, which understate the error (--max-evals for more)")
    if refused:
        messages.append(f"{refused} sweep(s) of the joint fit gave no number at some calibration point; it did not "
                        f"move there")
    best, s = answer(c)
    values = [float(x) for x in 10.0**best]
    nan = ([math.nan] * n, np.full((n, n), math.nan).tolist())
    if not s.spanned:
        messages.append("no Jacobian was measured: uncertainties not known")
        return (values, *nan)
    at = key(best)
    sigma = np.array([p[3] for p in cal], float)
    se = np.nan_to_num(model_se[at], nan=0.0)
    total = sigma / np.hypot(sigma, se)
    J = np.nan_to_num(s.slopes(best)) * total[:, None]  # in units of the total sigma
    cov = np.linalg.pinv(J.T @ J)
    # a fit that misses its points by more than their errors say (chi^2 per degree of freedom
    # above one) has errors larger than stated: the covariance is scaled by it, as scipy's
    # curve_fit does with absolute_sigma=False (Press et al., Numerical Recipes, 3rd ed., 15.6)
    f = s.level(best)
    ok = ~np.isnan(f) & has_number(seen[at])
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
        return (values, *nan)
    corr = cov / np.outer(sd, sd)
    return values, [float(xi * (10.0**sd_i - 10.0**-sd_i) / 2) for xi, sd_i in zip(values, sd)], corr.tolist()


def unbracketed_side(evals) -> str | None:
    """'upper' or 'lower' when the best of the evaluations (value, chi^2) is the last one
    evaluated on that side, i.e. chi^2 never rose again beyond it: the optimum may lie at or
    past that bound. None when a worse evaluation lies on each side of the best (bracketed),
    or with fewer than two evaluations."""
    if len(evals) < 2:
        return None
    x_best = min(evals, key=lambda e: e[1])[0]
    above = any(x > x_best for x, _ in evals)
    below = any(x < x_best for x, _ in evals)
    if not above and below:
        return "upper"
    if not below and above:
        return "lower"
    return None


def _unbracketed_message(parameter, best, side, bounds) -> str:
    lo, hi = bounds
    edge = hi if side == "upper" else lo
    at_range = edge == (parameter.hi if side == "upper" else parameter.lo)
    widen = (f"it is the end of {parameter.name}'s physical range" if at_range else
             f"widen --bounds past it (the physical range is {parameter.lo:g}..{parameter.hi:g})")
    return (f"{parameter.name}: the best value {best:.4g} is the {'highest' if side == 'upper' else 'lowest'} "
            f"evaluated and chi^2 fell towards the {side} bound {edge:g} without rising again: the optimum is "
            f"not bracketed and may lie at or beyond the bound, so its uncertainty is not known; {widen}")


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


def _plus_minus(sigma, sign) -> str:
    return f"{sign} {sigma:.2g} " if math.isfinite(sigma) else "(uncertainty not known) "


def format_calibration(c: Calibration) -> str:
    lines = [f"calibrated {f.effect}: {f.parameter} = {f.value:.4g} {_plus_minus(f.sigma, '±')}{f.unit} "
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
