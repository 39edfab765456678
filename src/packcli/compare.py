"""Hold model predictions against measurements: residuals, z-scores, flags and metrics.

Conventions (also in the README): residual = measured - predicted, so a positive residual or
bias means the model predicts too low; z = residual / the measurement's sigma and the
prediction's own (a DEM sweep's replicates and runs; models/base.py) in quadrature, so a DEM
point is not called a miss for its own noise; a point is flagged when |z| > 2 or the model is
used outside its range. Metrics of packing fractions are in
percentage points, angles in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .errors import InputError
from .observables import OBSERVABLES, display

Z_FLAG = 2.0


@dataclass
class Comparison:
    points: pd.DataFrame  # one row per (model, mixture, observable)
    metrics: dict  # model -> observable -> metric -> value
    models: list[str]
    case_id: str
    outcomes: list = None  # measured outcomes that are not numbers (no flow), beside each model's


def compare(case, models) -> Comparison:
    """Compare every model with the case's measurements."""
    meas = case.measurements
    if meas.empty:
        raise InputError("the case has no measurements to compare with (measurements.files is empty)",
                         file=str(case.file), field="measurements.files")
    frames, outcomes = [], []
    meas_out = meas[meas.outcome.astype(str) != ""] if "outcome" in meas else meas.iloc[0:0]
    meas = meas[meas.outcome.astype(str) == ""] if "outcome" in meas else meas
    for model in models:
        pred = model.predict(case)
        if pred.empty:
            continue
        for r in meas_out.itertuples():
            p = pred[(pred.mixture == r.mixture) & (pred.observable == r.observable)]
            said = "no prediction" if p.empty else (str(p.outcome.iloc[0]) if "outcome" in p and str(p.outcome.iloc[0])
                                                    not in ("", "nan") else f"{p.value.iloc[0]:.2f}")
            outcomes.append({"model": model.name, "mixture": r.mixture, "observable": r.observable,
                             "measured": r.outcome, "predicted": said, "agree": said == r.outcome})
        pred = pred[pred.value.notna()]
        pts = meas.merge(pred[["mixture", "observable", "value", "in_range", "anchored", "note", "sigma"]]
                         .rename(columns={"sigma": "sigma_predicted"}),
                         on=["mixture", "observable"], suffixes=("_measured", "_predicted"))
        pts = pts.rename(columns={"value_measured": "measured", "value_predicted": "predicted",
                                  "uncertainty": "sigma"})
        pts["sigma_predicted"] = pts.sigma_predicted.astype(float).fillna(0.0)
        pts.insert(0, "model", model.name)
        frames.append(pts)
    if not frames or all(f.empty for f in frames):
        names = ", ".join(m.name for m in models)
        raise InputError(f"no model prediction matches a measured (mixture, observable) for {names}",
                         field="--model")
    pts = pd.concat(frames, ignore_index=True)
    pts["x"] = [case.x_of(m) for m in pts.mixture]
    pts["residual"] = pts.measured - pts.predicted
    pts["z"] = pts.residual / np.hypot(pts.sigma, pts.sigma_predicted)
    pts["flag"] = [_flag(z, ok, a) for z, ok, a in zip(pts.z, pts.in_range, pts.anchored)]
    order = {lab: i for i, lab in enumerate(case.mixtures)}
    morder = {m.name: i for i, m in enumerate(models)}
    pts["_o"] = pts.mixture.map(order)
    pts["_m"] = pts.model.map(morder)
    pts = pts.sort_values(["_m", "observable", "_o"], kind="stable").drop(columns=["_o", "_m"])
    pts = pts[["model", "mixture", "x", "observable", "measured", "sigma", "predicted", "sigma_predicted", "residual", "z",
               "in_range", "anchored", "flag", "note", "source", "converted_from"]].reset_index(drop=True)
    model_names = list(dict.fromkeys(m.name for m in models))
    return Comparison(pts, {m: metrics_of(pts[pts.model == m]) for m in model_names}, model_names, case.id, outcomes)


def _flag(z: float, in_range: bool, anchored: bool = False) -> str:
    flags = ["anchor"] if anchored else []
    if abs(z) > Z_FLAG:
        flags.append(f"|z|>{Z_FLAG:g}")
    if not in_range:
        flags.append("out-of-range")
    return " ".join(flags)


def metrics_of(points: pd.DataFrame) -> dict:
    """Per-observable error metrics of one model's points (display units)."""
    out = {}
    for obs, g in points.groupby("observable", sort=False):
        scale, unit = display(obs)
        r = g.residual.to_numpy() * scale
        m = {
            "n": int(len(g)),
            "unit": "percentage points" if unit == "%" else unit,
            "rmse": float(np.sqrt(np.mean(r**2))),
            "mae": float(np.mean(np.abs(r))),
            "bias": float(np.mean(r)),  # mean(measured - predicted): > 0 means the model is too low
            "max_abs_residual": float(np.max(np.abs(r))),
            "chi2_per_point": float(np.mean(g.z.to_numpy() ** 2)),
            "n_flagged": int(((g.z.abs() > Z_FLAG) | ~g.in_range.astype(bool)).sum()),
            "n_out_of_range": int((~g.in_range.astype(bool)).sum()),
            "n_anchored": int(g.anchored.astype(bool).sum()),
        }
        free = ~g.anchored.astype(bool).to_numpy()
        if m["n_anchored"] and free.any():
            # anchored points reproduce model inputs by construction: the honest error excludes them
            m["rmse_excluding_anchored"] = float(np.sqrt(np.mean(r[free] ** 2)))
        if OBSERVABLES[obs].is_packing_fraction and len(g) > 1:
            m["optimum_measured"] = str(g.loc[g.measured.idxmax(), "mixture"])
            m["optimum_predicted"] = str(g.loc[g.predicted.idxmax(), "mixture"])
            m["max_measured"] = float(g.measured.max() * scale)
            m["max_predicted"] = float(g.predicted.max() * scale)
        out[str(obs)] = m
    return out


def format_table(c: Comparison) -> str:
    """The per-point table and the metrics, as plain text for a terminal."""
    lines = []
    for model in c.models:
        g = c.points[c.points.model == model]
        lines.append(f"model {model}")
        lines.append(f"  {'mixture':<8} {'observable':<11} {'measured':>16} {'predicted':>16} "
                     f"{'residual':>9} {'z':>7}  flag")
        for r in g.itertuples():
            s, unit = display(r.observable)
            k = OBSERVABLES[r.observable].decimals
            u = "%" if unit == "%" else ""
            meas = f"{r.measured * s:.{k}f} ± {r.sigma * s:.{k}f}{u}"
            pred = f"{r.predicted * s:.{k}f}" + (f" ± {r.sigma_predicted * s:.{k}f}{u}" if r.sigma_predicted > 0 else "")
            lines.append(f"  {r.mixture:<8} {r.observable:<11} {meas:>16} {pred:>16} "
                         f"{r.residual * s:>+9.{k}f} {r.z:>+7.1f}  {r.flag}")
        for obs, m in c.metrics[model].items():
            unit = "pt" if m["unit"] == "percentage points" else m["unit"]
            k = OBSERVABLES[obs].decimals
            line = (f"  {obs}: RMSE {m['rmse']:.{k}f}{' ' + unit if unit else ''}, MAE {m['mae']:.{k}f}, bias {m['bias']:+.{k}f}, "
                    f"max|res| {m['max_abs_residual']:.{k}f}, chi2/N {m['chi2_per_point']:.1f}, n {m['n']}")
            if "optimum_measured" in m:
                line += f"; optimum measured {m['optimum_measured']}, predicted {m['optimum_predicted']}"
            lines.append(line)
            if m["n_anchored"]:
                lines.append(f"  {obs}: {m['n_anchored']} point(s) anchored (model inputs); RMSE of the other "
                             f"{m['n'] - m['n_anchored']}: {m.get('rmse_excluding_anchored', float('nan')):.2f} {unit}")
            if m["n_out_of_range"]:
                lines.append(f"  {obs}: {m['n_out_of_range']} of {m['n']} predictions outside the model's range")
        for o in c.outcomes or []:
            if o["model"] == model:
                lines.append(f"  {o['mixture']} {o['observable']}: measured {o['measured']}, model {o['predicted']}"
                             f" ({'agree' if o['agree'] else 'disagree'})")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
