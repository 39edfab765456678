"""``packcli diagnose``: which physical effect is the model missing?

1. Triage, no new run: the dimensionless groups that decide which effects can matter at each
   measured point (polydispersity, size ratio, fines fraction; a granular Bond number where the
   case states a Hamaker constant) and how the residual correlates with each.
2. Sensitivity: for each candidate effect not in the model, the model is run with the effect at
   its probe strength (cached like every run); the response on every measured point is
   R = pred(model + effect) - pred(model). The residual r = measured - model is fitted as a
   non-negative multiple of R, weighted by 1/sigma^2 (sigma: the measurement's error and the
   model's, its replicates' scatter and each run's own error together, loop/predict.py):
   a = max(0, <R, r>_w / <R, R>_w). Reported: the fraction of the weighted squared residual
   explained, 1 - |r - aR|^2_w / |r|^2_w, with a 68 % interval (draws of the residual and of the
   response within their errors; R's error is the probe's and its reference's in quadrature),
   how many points resolve the response (|R| > 2 SE); the implied parameter
   (linear between the model's value and the probe), whether it lies in the effect's physical
   range — the explained fraction is computed with the fit capped at the range's edge, since an
   effect explains only what it can do at a physical strength; and the points that carry the
   evidence. All candidates are judged on the same points (those where every one gave a number).
   A probe that gives no number at a point (a cohesive powder arching over the funnel's orifice)
   is weakened there (x0.3, twice at most) and the response taken per unit of the parameter, so
   one strong probe does not throw the repose angles out of every candidate's evidence. An effect
   whose switching-on changes more than its strength (EEPA: another normal and rolling model)
   has its response measured from itself at zero strength; the switch's own shift is reported.
   A contender (the best candidate, and those it cannot be told from) whose fitted strength lies
   well away from its probe is run a second time,
   at that strength, on its evidence points: whether its response there is the linear one, and
   the strength the fit calls for read off both strengths (check_linearity).
3. Verdicts: a misfit within the uncertainties (chi^2/N < 2), or no candidate explaining a
   third of it, is said as such; a best candidate whose response no point resolves is
   "unresolved" — after the model and the contenders' probes were given replicates (up to
   MAX_REPLICATES) while their responses were resolved on none of their evidence points. Two
   candidates that both explain a third or more with overlapping intervals, or whose weighted
   responses are nearly collinear (cos > 0.95) and explain about as much, cannot be told apart
   by these data: the measurement not given yet where the two, each at its fitted strength,
   predict most differently is named, with both predictions and how well it must be known.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..constants import GRAVITY
from ..dem.experiments import MEASURED_BY
from ..dem import RUN_TIMEOUT_S
from ..dem.runner import what_runs_ended_in
from ..errors import CalculationFailed, InputError
from ..observables import OBSERVABLES, RATIO_OF_TWO
from .predict import plan_of, predict, prefetch, queue_requests

DEM_OBSERVABLES = tuple(MEASURED_BY)  # what the loop's runs predict
COLLINEAR = 0.95
CHI2_NOISE = 2.0
MIN_EXPLAINED = 1.0 / 3.0


@dataclass
class Diagnosis:
    model: str
    resolution: str
    ranking: list  # dicts, best first
    triage: list
    sentence: str
    chi2_per_point: float
    points: pd.DataFrame
    verdict: str  # "explained" | "ambiguous" | "unresolved" | "within_noise" | "unexplained"
    notes: list = field(default_factory=list)
    combinations: list = field(default_factory=list)  # joint_fits: several effects at once, best first


WEAKER_PROBES = 2  # how many times a probe that gives no number somewhere is weakened there
WEAKER_FACTOR = 0.3


def _shown(obs, delta):
    from ..observables import display

    k, unit = display(obs)
    return f"{k * delta:+.2f} {unit}".rstrip()


def triage(case, points: pd.DataFrame) -> list:
    from ..particles.psd import characteristic_diameter, radius_moments

    psds = [p.psd for p in case.powders.values()]
    d50 = [characteristic_diameter(p.psd, p.fit) for p in case.powders.values()]
    size_ratio = min(d50) / max(d50) if len(d50) > 1 else 1.0
    hamaker = case.hamaker_constant
    rows = []
    groups = {}
    for lab, mx in case.mixtures.items():
        mom = radius_moments(psds, [mx.fraction(n) for n in case.powders])
        g = {"polydispersity": mom.polydispersity, "fines_mass_fraction": case.x_of(lab)}
        if hamaker:
            d = 2 * mom.mean_radius_um * 1e-6
            # granular Bond number of the number-mean particle: van der Waals A d / (24 z0^2), z0 = 0.4 nm,
            # over its weight (Castellanos, Adv. Phys. 54, 263 (2005))
            weight = math.pi / 6 * d**3 * case.true_density * 1000 * GRAVITY
            g["bond_number"] = hamaker * d / (24 * (0.4e-9) ** 2) / weight
        groups[lab] = g
    for obs, gp in points.groupby("observable"):
        for name in groups[next(iter(groups))]:
            x = np.array([groups[m][name] for m in gp.mixture])
            y = (gp.residual / gp.sigma).to_numpy()
            r = float(np.corrcoef(x, y)[0, 1]) if len(x) > 2 and x.std() > 0 and y.std() > 0 else float("nan")
            rows.append({"observable": obs, "group": name, "correlation_with_z": r, "n": int(len(x))})
    rows.append({"observable": "-", "group": "size_ratio", "value": size_ratio})
    return rows


@dataclass
class Response:
    """What the runs measured for one candidate effect: its response at the probe strength on each
    measured point (NaN where it gave no number) and on every mixture of each DEM observable."""

    effect: str
    parameter: str
    unit: str
    lo: float  # the parameter's physical range
    hi: float
    now: float  # the model's value, the response is measured from
    probe: float
    at_points: np.ndarray
    by_observable: dict
    moves: tuple = ()
    failed_runs: int = 0
    # the response's standard error at each point (the probe's and its reference's prediction
    # errors in quadrature, per probe strength like the response); None: not known (0)
    at_points_se: np.ndarray | None = None

    def se(self) -> np.ndarray:
        return np.zeros_like(self.at_points) if self.at_points_se is None else np.asarray(self.at_points_se, float)


def probe_models(eff, base) -> list:
    """(settings, name) of the models a candidate's response is measured with: the model with the
    effect at its probe, and, for an effect whose switching-on changes more than its strength, at
    its reference (no strength)."""
    probe = {p.name: p.probe for p in eff.parameters}
    out = [(eff.apply(base.settings, eff.validate(probe)), f"{base.name}+{eff.name}")]
    if eff.reference:
        out.append((eff.apply(base.settings, eff.validate(eff.reference)), f"{base.name}+{eff.name}-zero"))
    return out


def measure_response(eff, base, points, base_pred, mixtures, run, measured_observables) -> tuple[Response, list]:
    """Run the effect at its probe (and, where the probe gives no number at a point, at weaker
    strengths there; from its reference where switching it on changes more than its strength);
    the response per probe strength at every point, and notes on how it was measured."""
    pname = eff.parameters[0].name
    probe = {p.name: p.probe for p in eff.parameters}
    plan = plan_of(points)
    models = probe_models(eff, base)
    pred, res = run(*models[0], plan)
    failed, notes = sum(not s.ok for s in res.runs), []
    ref_pred = base_pred
    now = eff.reference[pname] if eff.reference else eff.current_value(base.settings, pname)
    if eff.reference:
        # the response is the effect's strength alone: measured from the effect at no strength
        ref_pred, ref_res = run(*models[1], plan)
        failed += sum(not s.ok for s in ref_res.runs)
        shift = []
        for o in measured_observables:
            d = [ref_pred[k][0] - base_pred[k][0] for k in base_pred if k[1] == o and k in ref_pred]
            if d:
                shift.append(f"{o} by {_shown(o, float(np.mean(d)))} on average ({len(d)} points)")
        notes.append(f"{eff.name} at zero strength is not the model: switching it on moves "
                     f"{', '.join(shift) or 'nothing measured'}; its response is measured from there")
    # response per unit of the parameter at each point, each from the strongest probe that gave a
    # number there: a probe that arches the funnel (no flow) is weakened for those points only
    strength = {k: probe[pname] for k in pred}
    measured = list(zip(points.mixture, points.observable))
    missing = [k for k in measured if k in ref_pred and k not in pred]
    for attempt in range(1, WEAKER_PROBES + 1):
        if not missing or not eff.can_weaken():
            break
        weaker = now + (probe[pname] - now) * WEAKER_FACTOR**attempt
        wplan = plan_of(pd.DataFrame([{"mixture": m, "observable": o} for m, o in missing]))
        wpred, wres = run(eff.apply(base.settings, eff.validate({**probe, pname: weaker})),
                          f"{base.name}+{eff.name}+weak{attempt}", wplan)
        failed += sum(not s.ok for s in wres.runs)
        for k in missing:
            if k in wpred:
                pred[k], strength[k] = wpred[k], weaker
        found = [f"{m} {o}" for m, o in missing if (m, o) in wpred]
        if found:
            notes.append(f"{eff.name}: the probe gave no number at {', '.join(found)}; measured there at "
                         f"{pname} = {weaker:.3g} {eff.parameters[0].unit}")
        missing = [k for k in missing if k not in wpred]

    def per_unit(key):
        if key not in pred or key not in ref_pred or strength[key] == now:
            return math.nan
        return (pred[key][0] - ref_pred[key][0]) / (strength[key] - now)

    def per_unit_se(key):  # the difference of two predictions: their errors in quadrature
        if key not in pred or key not in ref_pred or strength[key] == now:
            return math.nan
        return math.hypot(pred[key][1], ref_pred[key][1]) / abs(strength[key] - now)

    span = probe[pname] - now  # responses are reported per probe strength (per-unit x span)
    p = eff.parameter(pname)
    return Response(eff.name, pname, p.unit, p.lo, p.hi, now, probe[pname],
                    np.array([per_unit(k) * span for k in measured]),
                    {o: np.array([per_unit((m, o)) * span for m in mixtures]) for o in DEM_OBSERVABLES},
                    tuple(eff.moves), failed, np.array([per_unit_se(k) * abs(span) for k in measured])), notes


def scale_cap(r) -> float:
    """The largest multiple of a response its effect reaches inside its physical range: an effect
    explains only what it does at a physical strength."""
    edge = r.hi if r.probe >= r.now else r.lo
    return max((edge - r.now) / (r.probe - r.now), 0.0) if r.probe != r.now else 0.0


def _fit(rw, Rw, r):
    """The non-negative multiple of one weighted response that fits the weighted residual, and the
    share it explains with the fit capped at the physical range's edge; rows of ``rw``/``Rw`` may be
    draws (the bootstrap), the last axis the points."""
    denom = np.sum(Rw * Rw, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(denom > 0, np.maximum(0.0, np.sum(Rw * rw, axis=-1) / np.where(denom > 0, denom, 1.0)), 0.0)
    a_used = np.minimum(a, scale_cap(r))
    tot = np.sum(rw * rw, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        explained = np.where(tot > 0, 1.0 - np.sum((rw - a_used[..., None] * Rw) ** 2, axis=-1) / np.where(
            tot > 0, tot, 1.0), 0.0)
    return a, a_used, np.maximum(explained, 0.0)


BOOTSTRAP_DRAWS = 2000
INTERVAL = (16.0, 84.0)  # percentiles: a 68 % interval, one sigma's worth
RESOLVED_SE = 2.0  # a response is resolved at a point where |R| > 2 SE


def rank(residual, sigma, labels, responses: list) -> tuple[list, float, np.ndarray, dict]:
    """The arithmetic of a diagnosis, on plain arrays: the residual (measured - model) at each
    point, its sigma, a label per point and each candidate's Response. Every candidate is judged
    on the points where all of them gave a number; the residual is fitted as a non-negative
    multiple a of each response (weighted 1/sigma^2), capped where the implied parameter leaves
    the physical range; explained = 1 - |r - a R|^2_w / |r|^2_w. Its interval: the 16-84 %
    spread (about the median, placed about the estimate) of draws that add to the residual a
    normal error of its sigma and to every response one of its SE (the same residual draws for
    every candidate); a response is resolved at the points where |R| > 2 SE. Returns (ranking
    best first, chi2/N on the common points, the common-point mask, effect -> weighted response
    there)."""
    residual, sigma = np.asarray(residual, float), np.asarray(sigma, float)
    w = 1.0 / sigma
    rw = residual * w
    common = np.all([np.isfinite(r.at_points) for r in responses], axis=0) if responses else \
        np.ones(len(residual), bool)
    rw_c = rw[common]
    chi2 = float(np.mean(rw_c**2)) if common.any() else float(np.mean(rw**2))
    idx = np.where(common)[0]
    rng = np.random.default_rng(20261217)  # fixed: a diagnosis of the same runs says the same
    rw_draws = rw_c + rng.standard_normal((BOOTSTRAP_DRAWS, len(rw_c)))  # (r + sigma z) / sigma
    ranking, weighted = [], {}
    for r in responses:
        Rw = r.at_points[common] * w[common]
        se = np.nan_to_num(r.se()[common], nan=0.0)
        weighted[r.effect] = Rw
        a, a_used, explained = (float(x) for x in _fit(rw_c, Rw, r))
        implied = r.now + a * (r.probe - r.now)
        # the strength the capped fit stands for, kept inside the range (now + cap x (probe - now)
        # may land a rounding past its edge): where judge_outcomes runs the effect
        used = min(max(r.now + a_used * (r.probe - r.now), min(r.lo, r.hi)), max(r.lo, r.hi))
        Rw_draws = Rw + rng.standard_normal((BOOTSTRAP_DRAWS, len(Rw))) * se * w[common]
        # the draws' spread about their median, put about the estimate: noise added to a residual
        # lowers what any fit explains, so the draws themselves sit low
        lo, mid, hi = np.percentile(_fit(rw_draws, Rw_draws, r)[2], (INTERVAL[0], 50.0, INTERVAL[1]))
        lo, hi = max(0.0, explained - (mid - lo)), min(1.0, explained + (hi - mid))
        resolved_mask = np.abs(r.at_points[common]) > RESOLVED_SE * se
        resolved = int(np.sum(resolved_mask))
        contrib = a_used * Rw * rw_c
        evidence = [labels[idx[i]] for i in np.argsort(-contrib)[:3] if contrib[i] > 0]
        ranking.append({"effect": r.effect, "explained": explained, "explained_lo": float(lo),
                        "explained_hi": float(hi), "scale": a, "scale_used": a_used, "parameter": r.parameter,
                        "unit": r.unit, "probe": r.probe, "now": r.now, "implied": implied, "strength_used": used, "in_range": r.lo <= implied <= r.hi,
                        "evidence": evidence, "failed_runs": r.failed_runs, "points_used": int(common.sum()),
                        "resolved_points": resolved, "resolved_at": [labels[idx[i]] for i in np.where(resolved_mask)[0]],
                        "moves": list(r.moves)})
    ranking.sort(key=lambda d: -d["explained"])
    return ranking, chi2, common, weighted


MAX_COMBINED = 3  # effects fitted together at most (the points of a diagnosis are few)


def most_combined(n_points: int) -> int:
    """The most effects AICc can weigh together on n points: its small-sample term needs
    n - k - 1 > 0 (so a pair needs 4 points), and at most MAX_COMBINED."""
    return min(MAX_COMBINED, max(n_points - 2, 0))


def joint_fits(residual, sigma, responses: list, common) -> list:
    """Several effects at once: the weighted residual fitted with every non-negative combination
    of up to MAX_COMBINED candidates' responses, each capped at its physical range (bounded linear
    least squares, scipy's lsq_linear), on the common points; the combinations compared by the
    Akaike information criterion with the small-sample correction, AICc = chi^2 + 2k +
    2k(k+1)/(n-k-1) (Burnham & Anderson, Model Selection and Multimodel Inference, 2002), k the
    effects fitted. Returns dicts best first: effects, their scales and implied values, explained,
    chi2, aicc (the empty combination is the model as it is)."""
    from itertools import combinations

    from scipy.optimize import lsq_linear

    w = 1.0 / np.asarray(sigma, float)[common]
    rw = np.asarray(residual, float)[common] * w
    n, tot = len(rw), float(rw @ rw)
    usable = [r for r in responses if np.any(r.at_points[common] != 0) and scale_cap(r) > 0]
    out = []
    for k in range(0, min(len(usable), most_combined(n)) + 1):
        for combo in combinations(usable, k):
            if k:
                A = np.column_stack([r.at_points[common] * w for r in combo])
                fit = lsq_linear(A, rw, bounds=(np.zeros(k), np.array([scale_cap(r) for r in combo])), method="bvls")
                scales, chi2 = fit.x, float(np.sum((rw - A @ fit.x) ** 2))
            else:
                scales, chi2 = np.zeros(0), tot
            aicc = chi2 + 2 * k + (2 * k * (k + 1) / (n - k - 1) if n - k - 1 > 0 else math.inf)
            out.append({"effects": [r.effect for r in combo], "scales": [float(a) for a in scales],
                        "implied": [float(r.now + a * (r.probe - r.now)) for r, a in zip(combo, scales)],
                        "parameters": [r.parameter for r in combo], "units": [r.unit for r in combo],
                        "explained": 1.0 - chi2 / tot if tot > 0 else 0.0, "chi2": chi2, "aicc": aicc})
    out.sort(key=lambda d: d["aicc"])
    return out


MAX_REPLICATES = 3  # replicates a diagnosis goes to for a contender's unresolved response


def _model_points(run, base, meas):
    """The model's predictions at the measured points and the points table (measured, model,
    residual, sigma: the measurement's and the prediction's errors together)."""
    base_pred, runs = run(base.settings, base.name, plan_of(meas))
    pts = []
    for r in meas.itertuples():
        if (r.mixture, r.observable) in base_pred:
            v, sem = base_pred[(r.mixture, r.observable)]
            pts.append({"mixture": r.mixture, "observable": r.observable, "measured": r.value, "model": v,
                        "residual": r.value - v, "sigma": math.hypot(r.uncertainty, sem)})
    if not pts:
        raise CalculationFailed(f"model {base.name} gave no number at the measured points: its runs ended in "
                                f"{what_runs_ended_in(runs.runs)}")
    return base_pred, pd.DataFrame(pts)


def _resolved_on_evidence(entry) -> bool:
    return bool(set(entry["evidence"]) & set(entry["resolved_at"])) or not entry["evidence"]


def diagnosis_inputs(case, model_name, candidates):
    """(the model, the candidates' names, the measured points to diagnose with, the outcomes to
    judge the verdict by), or an InputError naming what is wrong."""
    from ..dem.models import load_model
    from ..effects import EFFECTS, effect

    base = load_model(case, model_name)
    names = list(candidates) if candidates else [e for e in EFFECTS if e not in base.effects]
    for n in names:
        effect(n, field="--candidates")
    meas = case.measurements
    outcomes = meas[(meas.outcome.astype(str) != "") & meas.observable.isin(list(MEASURED_BY))]
    meas = meas[(meas.outcome.astype(str) == "") & meas.observable.isin(list(MEASURED_BY))]
    if meas.empty:
        raise InputError(f"no measured {', '.join(MEASURED_BY)} to diagnose with", field="measurements")
    return base, names, meas, outcomes


def probe_requests(base, names, meas) -> list:
    """(settings, name, plan) of the model and of these candidates' probes, on the measured points."""
    from ..effects import EFFECTS

    return [(base.settings, base.name, plan_of(meas))] + [(s, name, plan_of(meas)) for n in names
                                                          for s, name in probe_models(EFFECTS[n], base)]


def diagnose_dry_run(case, model_name="baseline", *, resolution="quick", candidates=None, jobs=1, replicates=None,
                     timeout_s=RUN_TIMEOUT_S):
    """The diagnosis's first queue (the model's and every candidate's probe runs) priced before
    anything runs (dem/sweep.py dry_run_queue): the least the diagnosis costs. Probes whose response
    is unresolved run again with more replicates, and the best candidates at other strengths
    (check_linearity); those depend on what the first queue measures."""
    from ..dem.sweep import dry_run_queue

    base, names, meas, _ = diagnosis_inputs(case, model_name, candidates)
    return dry_run_queue(case, queue_requests(case, probe_requests(base, names, meas)), resolution=resolution,
                         replicates=replicates, jobs=jobs, timeout_s=timeout_s)


def diagnose(case, model_name="baseline", *, resolution="quick", candidates=None, jobs=1, replicates=None,
             max_replicates=MAX_REPLICATES, timeout_s=RUN_TIMEOUT_S):
    from ..dem.sweep import RESOLUTIONS
    from ..effects import EFFECTS

    base, names, meas, outcomes = diagnosis_inputs(case, model_name, candidates)

    def run_with(k):
        def run(settings, name, plan):
            return predict(case, settings, name, plan, resolution=resolution, jobs=jobs, replicates=k,
                           timeout_s=timeout_s)
        return run

    mixtures = sorted(set(meas.mixture), key=list(case.mixtures).index)
    start = replicates or RESOLUTIONS[resolution].replicates
    reps = {n: start for n in names}  # each candidate's probe runs, and the model's (base_reps)
    base_reps = start
    def queue_runs(effect_names, k):
        """The model's and these candidates' probe runs at k replicates, in one queue."""
        return prefetch(case, probe_requests(base, effect_names, meas), resolution=resolution, jobs=jobs,
                        replicates=k, timeout_s=timeout_s)

    # every run known before any runs, in one queue, the dearest first (issue #14: one candidate's
    # sweep after another left a core idle while each waited for its slowest run)
    queue = queue_runs(names, start)
    queue_notes = []
    if queue is not None and queue.ran:
        queue_notes.append(f"one queue: {queue.ran} runs on {queue.jobs} core(s) in {queue.wall_time_s / 60:.1f} min "
                           f"wall, {queue.busy_s / 60:.1f} min of runs: the cores were "
                           f"{100 * queue.utilisation:.0f} % busy")
    while True:
        base_pred, points = _model_points(run_with(base_reps), base, meas)
        # every candidate's response first; then all are judged on the points where every one of
        # them gave a number (a run that failed or did not settle leaves its point out for all, so
        # no candidate looks better for having fewer points)
        responses, notes = [], list(queue_notes)
        for n in names:
            resp, more = measure_response(EFFECTS[n], base, points, base_pred, mixtures, run_with(reps[n]),
                                          sorted(set(meas.observable)))
            responses.append(resp)
            notes += more
        labels = [f"{m} {o}" for m, o in zip(points.mixture, points.observable)]
        ranking, chi2, common, weighted = rank(points.residual.to_numpy(), points.sigma.to_numpy(), labels,
                                               responses)
        # probes get replicates until the contenders' responses are resolved on their evidence
        # or the cap is reached (then the verdict can say "unresolved")
        unresolved = [e["effect"] for e in contenders(ranking) if not _resolved_on_evidence(e)]
        if not unresolved or chi2 < CHI2_NOISE or base_reps >= max(max_replicates, start):
            if unresolved and chi2 >= CHI2_NOISE and base_reps > start:
                queue_notes.append(f"{', '.join(unresolved)}: still resolved on none of its evidence points at "
                                   f"{base_reps} replicates (--max-replicates)")
                notes.append(queue_notes[-1])
            break
        base_reps += 1
        for n in unresolved:
            reps[n] = base_reps
        queue_notes.append(f"{', '.join(unresolved)}: response resolved (|R| > {RESOLVED_SE:g} SE) on none of its "
                           f"evidence points with {base_reps - 1} replicate(s): the model and its probe ran "
                           f"again with {base_reps}")
        queue_runs(unresolved, base_reps)
    run = run_with(base_reps)
    if not common.all():
        notes.append(f"left out (a candidate gave no number there): {', '.join(np.array(labels)[~common])}")
    notes += check_linearity(base, ranking, responses, points, base_pred, run)
    own_outcomes = []
    if not outcomes.empty:
        own_outcomes, more = judge_outcomes(base, ranking, outcomes, run)
        notes += more
    by_effect = {r.effect: (weighted[r.effect], r.by_observable) for r in responses}
    given = Given(set(zip(points.mixture, points.observable)), base_pred, mixtures,
                  points.groupby("observable").sigma.median().to_dict(), own_outcomes)
    verdict, sentence, more = _verdict(ranking, by_effect, chi2, given, base.name)
    combos = joint_fits(points.residual.to_numpy(), points.sigma.to_numpy(), responses, common)
    if len(names) > 1 and most_combined(int(common.sum())) < 2:
        notes.append(f"several at once: {int(common.sum())} point(s) weigh no two effects together by AICc (a pair "
                     "needs 4 points or more: measure more mixtures or observables)")
    if verdict not in ("within_noise",):
        sentence += together_text(combos)
    return Diagnosis(base.name, resolution, ranking, triage(case, points), sentence, chi2, points, verdict,
                     notes + more, combos)


# an AICc lead below this is no clear preference: models within 2 of the best both have
# substantial support (Burnham & Anderson, Model Selection and Multimodel Inference, 2nd ed.
# 2002, sec. 2.6)
CLEAR_AICC = 2.0


def together_text(combos) -> str:
    """The sentence's clause on several effects at once, where a combination leads the joint fit
    (nothing otherwise): by how much it leads the best single effect, and, by less than
    CLEAR_AICC, that the data do not clearly ask for more than one."""
    best = combos[0] if combos else None
    if not best or len(best["effects"]) < 2:
        return ""
    single = min((c["aicc"] for c in combos if len(c["effects"]) == 1), default=math.nan)
    text = (f". Together, by AICc: {combination_text(best)} explain {100 * best['explained']:.0f} % "
            f"(AICc {best['aicc']:.1f}; the best single effect {single:.1f})")
    if single - best["aicc"] < CLEAR_AICC:
        text += (f", ahead by less than {CLEAR_AICC:g}: these data do not clearly ask for more than one effect")
    return text


def combination_text(c) -> str:
    return " + ".join(f"{e} ({p} {v:.3g}{' ' + u if u != '1' else ''})"
                      for e, p, v, u in zip(c["effects"], c["parameters"], c["implied"], c["units"]))


OUTCOME_CANDIDATES = 3  # how many of the best candidates are run at their implied strength


def judge_outcomes(base, ranking, outcomes, run) -> tuple[list, list]:
    """Outcomes are evidence (a funnel that arched, measured as ``no_flow``): the model and each of
    the best candidates that explain a third or more are run at the outcome points, each at its
    implied strength (capped at its physical range), and what their runs end in is compared with
    the measurement. Adds ``outcomes`` (one dict per point) and ``outcomes_against`` to those
    ranking entries; returns (the model's own outcomes as those dicts, notes)."""
    from ..effects import EFFECTS

    def said(runs):
        out = []
        for r in outcomes.itertuples():
            predicted = runs.outcome(r.mixture, r.observable)
            out.append({"mixture": r.mixture, "observable": r.observable, "measured": r.outcome,
                        "predicted": predicted, "agree": predicted == r.outcome})
        return out

    plan = plan_of(outcomes)
    _, base_runs = run(base.settings, base.name, plan)
    own, notes = said(base_runs), []
    for entry in [e for e in ranking if e["explained"] >= MIN_EXPLAINED][:OUTCOME_CANDIDATES]:
        eff = EFFECTS[entry["effect"]]
        p = eff.parameter(entry["parameter"])
        value = entry["strength_used"]
        if p.integer:
            value = float(round(value))
        values = {q.name: (value if q.name == p.name else eff.current_value(base.settings, q.name))
                  for q in eff.parameters}
        _, runs = run(eff.apply(base.settings, eff.validate(values)), f"{base.name}+{eff.name}-implied", plan)
        mine = said(runs)
        entry["outcomes"], entry["outcomes_against"] = mine, sum(not s["agree"] for s in mine)
        entry["implied_run"] = value
        notes.append(f"{eff.name} at {p.name} = {value:.3g} {p.unit}: " + "; ".join(
            f"{s['mixture']} {s['observable']} {s['predicted']} (measured {s['measured']}; {base.name}: "
            f"{o['predicted']})" for s, o in zip(mine, own)))
    return own, notes


SECOND_STRENGTH_CHANGE = 0.25  # a fitted strength this far (in probe spans) from the probe is checked there
LINEAR_WITHIN = 0.2  # a response within 20 % (or 2 SE) of the linear one at the second strength is linear


def contenders(ranking) -> list:
    """The candidates a verdict may name: the best, if it explains a third or more, and those of
    the next best (OUTCOME_CANDIDATES in all) that do too and whose interval overlaps its own."""
    top = [e for e in ranking if e["explained"] >= MIN_EXPLAINED][:OUTCOME_CANDIDATES]
    return top[:1] + [e for e in top[1:] if e["explained_hi"] >= top[0]["explained_lo"]]


def check_linearity(base, ranking, responses, points, base_pred, run) -> list:
    """A second probe strength (issue #14): each contender (the best candidate and those it
    cannot be told from) whose fitted strength lies more than SECOND_STRENGTH_CHANGE probe spans
    from its probe is run at that strength (its ``strength_used``) on its evidence points (the
    candidates a verdict will not name are not: each second strength is runs at up to three
    points, heaps among them). The response there is
    compared with the linear one (the probe's, scaled): their ratio q (weighted least squares over
    the points, with its SE) and, from the piecewise-linear response through the model's value,
    the probe and the second strength, the strength the fitted amount of response calls for
    (``implied_two_strengths``). Adds ``linearity`` to those ranking entries; returns notes."""
    from ..effects import EFFECTS

    notes = []
    by_effect = {r.effect: r for r in responses}
    where = {f"{m} {o}": (m, o) for m, o in zip(points.mixture, points.observable)}
    index = {k: i for i, k in enumerate(zip(points.mixture, points.observable))}
    sigma = points.sigma.to_numpy()
    for entry in contenders(ranking):
        r, eff = by_effect[entry["effect"]], EFFECTS[entry["effect"]]
        p = eff.parameter(r.parameter)
        frac = (entry["strength_used"] - r.now) / (r.probe - r.now) if r.probe != r.now else 1.0
        keys = [where[label] for label in entry["evidence"] if label in where]
        if p.integer or abs(frac - 1.0) <= SECOND_STRENGTH_CHANGE or frac <= 0 or not keys:
            continue
        plan = plan_of(pd.DataFrame([{"mixture": m, "observable": o} for m, o in keys]))
        models = probe_models(eff, base)
        ref = run(*models[1], plan)[0] if eff.reference else base_pred
        values = {q.name: (entry["strength_used"] if q.name == p.name else q.probe) for q in eff.parameters}
        pred, _ = run(eff.apply(base.settings, eff.validate(values)), f"{base.name}+{eff.name}-second", plan)
        got = [k for k in keys if k in pred and k in ref and math.isfinite(r.at_points[index[k]])]
        if not got:
            notes.append(f"{eff.name} at its fitted {p.name} = {entry['strength_used']:.3g} {p.unit} gave no number "
                         f"on its evidence points: its linearity is not known")
            continue
        w = np.array([1.0 / sigma[index[k]] for k in got])
        linear = np.array([r.at_points[index[k]] * frac for k in got]) * w  # what the probe's slope predicts
        second = np.array([pred[k][0] - ref[k][0] for k in got]) * w
        second_se = np.array([math.hypot(pred[k][1], ref[k][1]) for k in got]) * w
        q = float(linear @ second / (linear @ linear)) if linear @ linear > 0 else math.nan
        q_se = float(math.sqrt(np.sum((linear * second_se) ** 2)) / (linear @ linear)) if linear @ linear > 0 else \
            math.nan
        # the response's size in probe units along the strength: 0 at the model's value, 1 at the
        # probe, q x frac at the second strength; the fitted amount (entry["scale"]) read off it
        knots = sorted([(r.now, 0.0), (r.probe, 1.0), (entry["strength_used"], q * frac)])
        implied = _strength_for(knots, entry["scale"])
        if implied is not None:
            implied = min(max(implied, min(r.lo, r.hi)), max(r.lo, r.hi))
        is_linear = bool(abs(q - 1.0) <= max(LINEAR_WITHIN, 2 * q_se))
        entry["linearity"] = {"strength": entry["strength_used"], "ratio": q, "ratio_se": q_se,
                              "points": [f"{m} {o}" for m, o in got], "linear": is_linear,
                              "implied_two_strengths": implied}
        shown = f"{implied:.3g} {p.unit}" if implied is not None else "not readable off the two strengths"
        notes.append(f"{eff.name} at {p.name} = {entry['strength_used']:.3g} {p.unit} (its fitted strength) responds "
                     f"{q:.2f} ± {q_se:.2f} times the probe's linear response on {', '.join(entry['linearity']['points'])}: "
                     + ("linear within the noise" if is_linear else "the response bends")
                     + f"; from both strengths the fit calls for {p.name} = {shown} "
                       f"(linear: {entry['implied']:.3g})")
    return notes


def _strength_for(knots, size):
    """The strength at which the piecewise-linear response through ``knots`` ((strength, size)
    sorted by strength) reaches ``size``: on the first segment that brackets it, else extrapolated
    from the last segment (a size beyond the last knot's) or the first; None if that segment is
    flat."""
    segments = list(zip(knots, knots[1:]))
    for (s0, y0), (s1, y1) in segments:
        if min(y0, y1) <= size <= max(y0, y1) and y1 != y0:
            return s0 + (size - y0) * (s1 - s0) / (y1 - y0)
    (s0, y0), (s1, y1) = segments[-1] if size > knots[-1][1] else segments[0]
    return s0 + (size - y0) * (s1 - s0) / (y1 - y0) if y1 != y0 else None


# typical lab errors, to weigh an observable nobody measured yet against the others when naming the
# measurement that would separate two effects (the registry's, ASSUMED: observables.py)
TYPICAL_SIGMA = {o: OBSERVABLES[o].typical_sigma for o in DEM_OBSERVABLES}


@dataclass
class Given:
    """What the user gave and the model predicts: the measured (mixture, observable) points, the
    model's predictions at every run point, the mixtures of the responses, and each measured
    observable's typical sigma."""

    measured: set
    model: dict
    mixtures: list
    sigma: dict
    outcomes: list = field(default_factory=list)  # the model's own runs at the measured outcomes


def _interval(r) -> str:
    return f"{100 * r['explained']:.0f} % ({100 * r['explained_lo']:.0f}-{100 * r['explained_hi']:.0f} %)"


def _verdict(ranking, responses, chi2, given: Given, model):
    notes = []
    missed = [o for o in given.outcomes if not o["agree"]]
    if chi2 < CHI2_NOISE and missed:
        return "unexplained", (f"{model} fits the numbers within the uncertainties (chi2/N = {chi2:.1f}) but not the "
                               "measured outcomes: " + ", ".join(f"{o['mixture']} {o['observable']} {o['predicted']} "
                                                                 f"(measured {o['measured']})" for o in missed)), notes
    if chi2 < CHI2_NOISE:
        return "within_noise", (f"{model} fits within the uncertainties (chi2/N = {chi2:.1f}): no effect is needed "
                                "to explain these data"), notes
    if not ranking or ranking[0]["explained"] < MIN_EXPLAINED:
        best = ranking[0]["effect"] if ranking else "none"
        return "unexplained", (f"no candidate explains the misfit of {model} (chi2/N = {chi2:.1f}); the best, {best}, "
                               f"explains {100 * (ranking[0]['explained'] if ranking else 0):.0f} %"), notes
    # a candidate whose runs at its implied strength contradict a measured outcome is out of the
    # running, however much of the numbers it explains
    against = [e for e in ranking if e.get("outcomes_against")]
    pool = [e for e in ranking if not e.get("outcomes_against")]
    if against:
        said = "; ".join(f"{e['effect']} at its implied strength: " + ", ".join(
            f"{o['mixture']} {o['predicted']} (measured {o['measured']})" for o in e["outcomes"] if not o["agree"])
            for e in against)
        notes.append(f"against the measured outcomes: {said}")
        if not pool or pool[0]["explained"] < MIN_EXPLAINED:
            return "unexplained", (f"no candidate explains the misfit of {model} and the measured outcomes together: "
                                   f"{said}"), notes
    top, ranking = pool[0], pool
    lead = (f" ({', '.join(e['effect'] for e in against if e['explained'] > top['explained'])} explained more of the "
            "numbers but not the measured outcomes)") if any(e["explained"] > top["explained"] for e in against) else ""
    if top["resolved_points"] == 0:
        return "unresolved", (f"{top['effect']} would explain {_interval(top)} of the misfit of {model}, but its "
                              "response is within the runs' noise at every point (|R| < 2 SE): more replicates "
                              "(--replicates) would resolve it"), notes
    for second in ranking[1:]:
        a, b = responses[top["effect"]][0], responses[second["effect"]][0]
        cos = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))) if np.linalg.norm(a) and np.linalg.norm(b) else 0
        overlap = second["explained"] >= MIN_EXPLAINED and second["explained_hi"] >= top["explained_lo"]
        alike = second["explained"] > MIN_EXPLAINED and cos > COLLINEAR and top["explained"] - second["explained"] < 0.15
        if not (overlap or alike):
            continue
        why = ("their intervals overlap" if overlap else f"their responses are collinear on these data, cos = {cos:.2f}")
        return "ambiguous", (f"{top['effect']} and {second['effect']} explain the misfit alike ({_interval(top)} and "
                             f"{_interval(second)}; {why}): these data cannot separate them; "
                             + _separating_measurement(top, second, responses, given)), notes
    unit = top["unit"] if top["unit"] != "1" else ""
    rng = "inside" if top["in_range"] else "OUTSIDE"
    sentence = (f"{top['effect']} explains {_interval(top)} of the misfit of {model}, mostly "
                f"{', '.join(top['evidence']) or 'spread over the points'}; implied {top['parameter']} "
                f"{top['implied']:.3g} {unit}".rstrip() + f" ({rng} its physical range)")
    if top.get("outcomes"):
        sentence += "; its runs there give the measured outcomes (" + ", ".join(
            f"{o['mixture']} {o['measured']}" for o in top["outcomes"]) + ")"
    return "explained", sentence + lead, notes


def _separating_measurement(top, second, responses, given: Given) -> str:
    """The measurement not given yet where the two effects, each at its fitted strength, predict
    most differently (in units of the observable's typical error), with both predictions: how well
    it must be known to tell them apart."""
    from ..observables import display

    best = None
    for o in DEM_OBSERVABLES:
        full1, full2 = responses[top["effect"]][1].get(o), responses[second["effect"]][1].get(o)
        if full1 is None or full2 is None:
            continue
        for i, m in enumerate(given.mixtures):
            if (m, o) in given.measured or (m, o) not in given.model or not (np.isfinite(full1[i]) and np.isfinite(full2[i])):
                continue
            if o in RATIO_OF_TWO and sum((m, x) in given.measured for x in RATIO_OF_TWO) >= 2:
                continue  # two of bulk, tap and their ratio given are the third
            v1 = given.model[(m, o)][0] + top["scale_used"] * full1[i]
            v2 = given.model[(m, o)][0] + second["scale_used"] * full2[i]
            score = abs(v1 - v2) / given.sigma.get(o, TYPICAL_SIGMA[o])
            if best is None or score > best[0]:
                best = (score, m, o, v1, v2)
    if best is None:
        return ("no measurement these runs predict that is not given already would (a new mixture or "
                "observable would need runs of its own)")
    _, m, o, v1, v2 = best
    k, unit = display(o)
    return (f"measuring {OBSERVABLES[o].phrase or o} of {m} would: {top['effect']} predicts {k * v1:.3g}, "
            f"{second['effect']} {k * v2:.3g} {unit}".rstrip()
            + f", so it must be known to better than ±{k * abs(v1 - v2) / 4:.2g} {unit}".rstrip()
            + " (the two 2 sigma apart)")


def format_diagnosis(d: Diagnosis) -> str:
    lines = [f"diagnosis of {d.model} (resolution {d.resolution}); chi2/N of the model: {d.chi2_per_point:.1f}",
             f"  {'effect':<24} {'explained':>9} {'68 % interval':>13} {'resolved':>8} {'implied':>12} {'unit':<6} "
             f"{'range':<6} evidence"]
    for r in d.ranking:
        band = f"{100 * r['explained_lo']:.0f}-{100 * r['explained_hi']:.0f} %"
        lines.append(f"  {r['effect']:<24} {100 * r['explained']:>8.0f}% {band:>13} "
                     f"{r['resolved_points']:>3}/{r['points_used']:<4} {r['implied']:>12.4g} {r['unit']:<6} "
                     f"{'in' if r['in_range'] else 'OUT':<6} {', '.join(r['evidence'])}")
    if d.combinations:
        lines.append("  several at once (best by AICc):")
        for c in d.combinations[:3]:
            lines.append(f"    AICc {c['aicc']:>8.1f}  {100 * c['explained']:>4.0f} %  {combination_text(c) or '(the model as it is)'}")
    lines.append("")
    lines.append(d.sentence)
    lines += [f"note: {n}" for n in d.notes]
    return "\n".join(lines) + "\n"


def diagnosis_figure(d: Diagnosis):
    from ..plots import plt

    fig, ax = plt.subplots(figsize=(7, 0.5 + 0.45 * max(1, len(d.ranking))))
    names = [r["effect"] for r in d.ranking][::-1]
    vals = [100 * r["explained"] for r in d.ranking][::-1]
    ax.barh(names, vals, color=["C2" if v >= 100 * MIN_EXPLAINED else "C7" for v in vals])
    ax.axvline(100 * MIN_EXPLAINED, color="k", lw=0.8, ls="--")
    ax.set_xlim(0, 100)
    ax.set_xlabel("share of the weighted misfit explained [%]")
    ax.set_title(f"diagnosis of {d.model}", fontsize=10)
    fig.tight_layout()
    return fig


def to_document(d: Diagnosis) -> dict:
    return {"model": d.model, "resolution": d.resolution, "verdict": d.verdict, "sentence": d.sentence,
            "chi2_per_point": d.chi2_per_point, "ranking": d.ranking, "triage": d.triage, "notes": d.notes,
            "combinations": d.combinations,
            "points": d.points.to_dict(orient="records")}
