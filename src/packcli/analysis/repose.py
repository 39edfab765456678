"""Angle of repose of a heap of spheres.

The heap's surface is the highest particle top (z + r) in each radial bin (and
azimuthal sectors) about the heap axis; the flank outward of the crest (the highest bin: the axis
for a cone), between ``lo`` and ``hi`` of the heap height (default 20-80 %, away from the rounded
tip and the foot), is fitted with a straight line, one per sector. The angle is the mean over sectors, and R^2 says how straight the flank was. Its
uncertainty is the larger of two standard errors of that mean: the spread between the sectors,
and the sectors' own line fits (each slope's SE from its residuals). The spread alone is an SD
from 2-4 numbers: over six seeds of the test case's cohesive, rolling-resistant heaps (SD 4.8-6.2
deg, benchmarks/seed_scatter.py, docs/results/heap-seed-scatter.csv) single heaps claimed 0.36 deg
from two sectors that happened to agree on a crooked flank (R^2 0.40), whose fits said 3.7 deg.
"""

from __future__ import annotations

import math

import numpy as np


def heap_profile(x, y, z, r, *, center=(0.0, 0.0), radius: float, bin_width: float, sectors: int = 1,
                 percentile: float = 100.0, floor: float = 0.0):
    """Surface height per (sector, radial bin); NaN where a bin holds no particle."""
    x, y, z, r = (np.asarray(a, float) for a in (x, y, z, r))
    rho = np.hypot(x - center[0], y - center[1])
    phi = np.mod(np.arctan2(y - center[1], x - center[0]), 2 * np.pi)
    nb = max(2, int(radius / bin_width))
    edges = np.linspace(0.0, radius, nb + 1)
    mids = 0.5 * (edges[:-1] + edges[1:])
    top = z + r - floor
    ib = np.digitize(rho, edges) - 1
    isec = np.minimum((phi / (2 * np.pi) * sectors).astype(int), sectors - 1)
    prof = np.full((sectors, nb), np.nan)
    ok = (ib >= 0) & (ib < nb)
    for s in range(sectors):
        for b in range(nb):
            sel = ok & (ib == b) & (isec == s)
            if sel.any():
                prof[s, b] = np.percentile(top[sel], percentile)
    return mids, prof


def _fit(m, h, lo, hi):
    good = np.isfinite(h)
    if good.sum() < 3:
        return None
    hmax = np.nanmax(h)
    band = good & (h >= lo * hmax) & (h <= hi * hmax)
    # the flank falls outward from the crest: inside it a heap that rose around the orifice (a
    # crater, measured on the paper case's most adhesive S heap: crest 5.5 mm at 1.6 mm from the
    # axis, 3.1 mm on it) rises, and mixing the two sides fitted 20.6 deg at R^2 0.56. A surface
    # that rises to the rim has no outer flank: the whole band is fitted, and its angle below
    # zero fails the physical check (dem/experiments/repose.py)
    outer = band & (m >= m[int(np.nanargmax(h))])
    sel = outer if outer.sum() >= 3 else band
    if sel.sum() < 3:
        return None
    A = np.column_stack([m[sel], np.ones(sel.sum())])
    (slope, icpt), *_ = np.linalg.lstsq(A, h[sel], rcond=None)
    pred = A @ np.array([slope, icpt])
    ss_res = float(np.sum((h[sel] - pred) ** 2))
    ss_tot = float(np.sum((h[sel] - h[sel].mean()) ** 2))
    n = int(sel.sum())
    # the slope's standard error from the residuals (n - 2 degrees of freedom), as an angle
    sxx = float(np.sum((m[sel] - m[sel].mean()) ** 2))
    slope_se = math.sqrt(ss_res / (n - 2) / sxx) if sxx > 0 else float("nan")
    angle_se = math.degrees(slope_se / (1.0 + slope**2))
    return math.degrees(math.atan(-slope)), (1 - ss_res / ss_tot) if ss_tot > 0 else float("nan"), n, angle_se


def angle_of_repose(x, y, z, r, *, center=(0.0, 0.0), radius: float, bin_width: float | None = None,
                    sectors: int = 4, lo: float = 0.2, hi: float = 0.8, floor: float = 0.0) -> dict:
    r = np.asarray(r, float)
    bw = bin_width or 2.0 * r.max()
    mids, prof = heap_profile(x, y, z, r, center=center, radius=radius, bin_width=bw, sectors=sectors, floor=floor)
    fits = [_fit(mids, prof[s], lo, hi) for s in range(sectors)]
    good = [f for f in fits if f is not None]
    if not good:
        return {"repose_deg": float("nan"), "note": "no heap flank to fit", "sectors": sectors}
    angles = np.array([f[0] for f in good])
    r2 = np.array([f[1] for f in good])
    between = float(angles.std(ddof=1) / math.sqrt(len(angles))) if len(angles) > 1 else float("nan")
    fit = float(math.sqrt(np.mean([f[3] ** 2 for f in good]) / len(good)))
    _, whole = heap_profile(x, y, z, r, center=center, radius=radius, bin_width=bw, sectors=1, floor=floor)
    crest = int(np.nanargmax(whole[0]))
    return {
        "repose_deg": float(angles.mean()),
        "repose_sem": float(np.nanmax([between, fit])) if math.isfinite(between) or math.isfinite(fit) else math.nan,
        "repose_between_sectors_sem": between,
        "repose_fit_sem": fit,
        "repose_sector_deg": angles.tolist(),
        "repose_r2": float(r2.mean()),
        "heap_height": float(np.nanmax(whole)),
        "heap_crest_radius": float(mids[crest]),  # the axis (half a bin) for a cone
        "heap_axis_height": float(whole[0][0]) if np.isfinite(whole[0][0]) else math.nan,
        "sectors_fitted": len(good),
    }
