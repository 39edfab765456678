"""``packcli diagnose``: which physical effect is the model missing?

1. Triage, no new run: the dimensionless groups that decide which effects can matter at each
   measured point (polydispersity, size ratio, fines fraction; a granular Bond number where the
   case states a Hamaker constant) and how the residual correlates with each.
2. Sensitivity: for each candidate effect not in the model, the model is run with the effect at
   its probe strength (cached like every run); the response on every measured point is
   R = pred(model + effect) - pred(model). The residual r = measured - model is fitted as a
   non-negative multiple of R, weighted by 1/sigma^2 (sigma: the measurement's and the DEM
   replicates' errors together):  a = max(0, <R, r>_w / <R, R>_w). Reported: the fraction of
   the weighted squared residual explained, 1 - |r - aR|^2_w / |r|^2_w; the implied parameter
   (linear between the model's value and the probe), whether it lies in the effect's physical
   range — the explained fraction is computed with the fit capped at the range's edge, since an
   effect explains only what it can do at a physical strength; and the points that carry the
   evidence. All candidates are judged on the same points (those where every one gave a number).
   A probe that gives no number at a point (a cohesive powder arching over the funnel's orifice)
   is weakened there (x0.3, twice at most) and the response taken per unit of the parameter, so
   one strong probe does not throw the repose angles out of every candidate's evidence. An effect
   whose switching-on changes more than its strength (EEPA: another normal and rolling model)
   has its response measured from itself at zero strength; the switch's own shift is reported.
3. Verdicts: two candidates whose weighted responses are nearly collinear (cos > 0.95) and
   explain about as much cannot be told apart by these data — the observable the DEM predicts
   where their responses differ most is named as the measurement that would. A misfit within the
   uncertainties (chi^2/N < 2), or no candidate explaining a third of it, is said as such.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..constants import GRAVITY
from ..dem.experiments import MEASURED_BY
from ..errors import InputError
from .predict import plan_of, predict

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
    verdict: str  # "explained" | "ambiguous" | "within_noise" | "unexplained"
    notes: list = field(default_factory=list)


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


def measure_response(eff, base, points, base_pred, mixtures, run, measured_observables) -> tuple[Response, list]:
    """Run the effect at its probe (and, where the probe gives no number at a point, at weaker
    strengths there; from its reference where switching it on changes more than its strength);
    the response per probe strength at every point, and notes on how it was measured."""
    pname = eff.parameters[0].name
    probe = {p.name: p.probe for p in eff.parameters}
    plan = plan_of(points)
    pred, res = run(eff.apply(base.settings, eff.validate(probe)), f"{base.name}+{eff.name}", plan)
    failed, notes = sum(not s.ok for s in res.runs), []
    ref_pred = base_pred
    now = eff.reference[pname] if eff.reference else eff.current_value(base.settings, pname)
    if eff.reference:
        # the response is the effect's strength alone: measured from the effect at no strength
        ref_pred, ref_res = run(eff.apply(base.settings, eff.validate(eff.reference)), f"{base.name}+{eff.name}-zero",
                                plan)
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

    span = probe[pname] - now  # responses are reported per probe strength (per-unit x span)
    p = eff.parameter(pname)
    return Response(eff.name, pname, p.unit, p.lo, p.hi, now, probe[pname],
                    np.array([per_unit(k) * span for k in measured]),
                    {o: np.array([per_unit((m, o)) * span for m in mixtures]) for o in DEM_OBSERVABLES},
                    tuple(eff.moves), failed), notes


def rank(residual, sigma, labels, responses: list) -> tuple[list, float, np.ndarray, dict]:
    """The arithmetic of a diagnosis, on plain arrays: the residual (measured - model) at each
    point, its sigma, a label per point and each candidate's Response. Every candidate is judged
    on the points where all of them gave a number; the residual is fitted as a non-negative
    multiple a of each response (weighted 1/sigma^2), capped where the implied parameter leaves
    the physical range; explained = 1 - |r - a R|^2_w / |r|^2_w. Returns (ranking best first,
    chi2/N on the common points, the common-point mask, effect -> weighted response there)."""
    residual, sigma = np.asarray(residual, float), np.asarray(sigma, float)
    w = 1.0 / sigma
    rw = residual * w
    common = np.all([np.isfinite(r.at_points) for r in responses], axis=0) if responses else \
        np.ones(len(residual), bool)
    rw_c = rw[common]
    chi2 = float(np.mean(rw_c**2)) if common.any() else float(np.mean(rw**2))
    tot = float(np.sum(rw_c**2))
    idx = np.where(common)[0]
    ranking, weighted = [], {}
    for r in responses:
        Rw = r.at_points[common] * w[common]
        weighted[r.effect] = Rw
        denom = float(Rw @ Rw)
        a = max(0.0, float(Rw @ rw_c) / denom) if denom > 0 else 0.0
        implied = r.now + a * (r.probe - r.now)
        # an effect can explain only what it does inside its physical range: the fit is capped there
        edge = r.hi if r.probe >= r.now else r.lo
        a_max = (edge - r.now) / (r.probe - r.now) if r.probe != r.now else 0.0
        a_used = min(a, max(a_max, 0.0))
        explained = 1.0 - float(np.sum((rw_c - a_used * Rw) ** 2)) / tot if tot > 0 else 0.0
        contrib = a_used * Rw * rw_c
        evidence = [labels[idx[i]] for i in np.argsort(-contrib)[:3] if contrib[i] > 0]
        ranking.append({"effect": r.effect, "explained": max(0.0, explained), "scale": a, "parameter": r.parameter,
                        "unit": r.unit, "probe": r.probe, "implied": implied, "in_range": r.lo <= implied <= r.hi,
                        "evidence": evidence, "failed_runs": r.failed_runs, "points_used": int(common.sum()),
                        "moves": list(r.moves)})
    ranking.sort(key=lambda d: -d["explained"])
    return ranking, chi2, common, weighted


def diagnose(case, model_name="baseline", *, resolution="quick", candidates=None, jobs=1, replicates=None):
    from ..dem.models import load_model
    from ..effects import EFFECTS

    base = load_model(case, model_name)
    names = list(candidates) if candidates else [e for e in EFFECTS if e not in base.effects]
    for n in names:
        if n not in EFFECTS:
            raise InputError(f"unknown effect {n!r} (known: {', '.join(EFFECTS)})", field="--candidates")
    meas = case.measurements
    meas = meas[(meas.outcome.astype(str) == "") & meas.observable.isin(list(MEASURED_BY))]
    if meas.empty:
        raise InputError("no measured bulk_pf, tap_pf or repose_deg to diagnose with", field="measurements")

    def run(settings, name, plan):
        return predict(case, settings, name, plan, resolution=resolution, jobs=jobs, replicates=replicates)

    mixtures = sorted(set(meas.mixture), key=list(case.mixtures).index)
    base_pred, _ = run(base.settings, base.name, plan_of(meas))
    pts = []
    for r in meas.itertuples():
        if (r.mixture, r.observable) in base_pred:
            v, sem = base_pred[(r.mixture, r.observable)]
            pts.append({"mixture": r.mixture, "observable": r.observable, "measured": r.value, "model": v,
                        "residual": r.value - v, "sigma": math.hypot(r.uncertainty, sem)})
    points = pd.DataFrame(pts)
    if points.empty:
        raise InputError(f"model {base.name} has no finished run at the measured points", field="--model")
    # every candidate's response first; then all are judged on the points where every one of
    # them gave a number (a run that failed or did not settle leaves its point out for all, so
    # no candidate looks better for having fewer points)
    responses, notes = [], []
    for n in names:
        resp, more = measure_response(EFFECTS[n], base, points, base_pred, mixtures, run,
                                      sorted(set(meas.observable)))
        responses.append(resp)
        notes += more
    labels = [f"{m} {o}" for m, o in zip(points.mixture, points.observable)]
    ranking, chi2, common, weighted = rank(points.residual.to_numpy(), points.sigma.to_numpy(), labels, responses)
    if not common.all():
        notes.append(f"left out (a candidate gave no number there): {', '.join(np.array(labels)[~common])}")
    by_effect = {r.effect: (weighted[r.effect], r.by_observable) for r in responses}
    verdict, sentence, more = _verdict(ranking, by_effect, chi2, set(points.observable), base.name)
    return Diagnosis(base.name, resolution, ranking, triage(case, points), sentence, chi2, points, verdict,
                     notes + more)


def _verdict(ranking, responses, chi2, measured, model):
    notes = []
    if chi2 < CHI2_NOISE:
        return "within_noise", (f"{model} fits within the uncertainties (chi2/N = {chi2:.1f}): no effect is needed "
                                "to explain these data"), notes
    if not ranking or ranking[0]["explained"] < MIN_EXPLAINED:
        best = ranking[0]["effect"] if ranking else "none"
        return "unexplained", (f"no candidate explains the misfit of {model} (chi2/N = {chi2:.1f}); the best, {best}, "
                               f"explains {100 * (ranking[0]['explained'] if ranking else 0):.0f} %"), notes
    top = ranking[0]
    if len(ranking) > 1 and ranking[1]["explained"] > MIN_EXPLAINED:
        second = ranking[1]
        a, b = responses[top["effect"]][0], responses[second["effect"]][0]
        cos = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))) if np.linalg.norm(a) and np.linalg.norm(b) else 0
        if cos > COLLINEAR and top["explained"] - second["explained"] < 0.15:
            which = _separating_observable(responses[top["effect"]][1], responses[second["effect"]][1], measured)
            return "ambiguous", (f"{top['effect']} and {second['effect']} explain the misfit alike "
                                 f"({100 * top['explained']:.0f} % and {100 * second['explained']:.0f} %; their responses "
                                 f"are collinear on these data, cos = {cos:.2f}): these data cannot separate them; "
                                 f"measuring {which} would"), notes
    unit = top["unit"] if top["unit"] != "1" else ""
    rng = "inside" if top["in_range"] else "OUTSIDE"
    sentence = (f"{top['effect']} explains {100 * top['explained']:.0f} % of the misfit of {model}, mostly "
                f"{', '.join(top['evidence']) or 'spread over the points'}; implied {top['parameter']} "
                f"{top['implied']:.3g} {unit}".rstrip() + f" ({rng} its physical range)")
    return "explained", sentence, notes


def _separating_observable(full1, full2, measured):
    best, score = None, -1.0
    for o in DEM_OBSERVABLES:
        a, b = full1[o], full2[o]
        ok = np.isfinite(a) & np.isfinite(b)
        if not ok.any():
            continue
        scale = max(np.abs(a[ok]).max(), np.abs(b[ok]).max(), 1e-12)
        s = float(np.abs(a[ok] - b[ok]).max() / scale) + (0.5 if o not in measured else 0.0)
        if s > score:
            best, score = o, s
    names = {"hausner_ratio": "the bulk and the tap density (Hausner ratio)", "repose_deg": "the angle of repose",
             "bulk_pf": "the bulk (poured) density", "tap_pf": "the tap density"}
    return names.get(best, best or "another observable")


def format_diagnosis(d: Diagnosis) -> str:
    lines = [f"diagnosis of {d.model} (resolution {d.resolution}); chi2/N of the model: {d.chi2_per_point:.1f}",
             f"  {'effect':<20} {'explained':>9} {'implied':>12} {'unit':<6} {'range':<6} evidence"]
    for r in d.ranking:
        lines.append(f"  {r['effect']:<20} {100 * r['explained']:>8.0f}% {r['implied']:>12.4g} {r['unit']:<6} "
                     f"{'in' if r['in_range'] else 'OUT':<6} {', '.join(r['evidence'])}")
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
            "points": d.points.to_dict(orient="records")}
