"""Random close packing of a size distribution of hard spheres: the 1-D algorithm of Farr & Groot.

Farr & Groot, "Close packing density of polydisperse hard spheres", J. Chem. Phys. 131, 244104
(2009); Farr, "Random close packing fractions of lognormal distributions of hard spheres",
Powder Technol. 245, 28 (2013), arXiv:1306.1442. Written from the papers' description (see
shared/packing-notes.md):

1. A random line through a 3-D packing cuts each sphere in a chord. A sphere of diameter D is hit
   in proportion to D^2 and its chord lengths on [0, D] have density 2 L / D^2, so the rods'
   length density is P(L) ~ L * (number of spheres with D > L).
2. N rods at evenly spaced quantiles of P(L), longest first.
3. Greedy packing on the line: the first rod opens a gap f L; each next rod goes into the
   largest open gap g, which becomes two gaps, f L and max(g - (1 + f) L, f L).
4. phi_RCP = sum(L) / (sum(L) + sum(gaps)); f = 0.7654 makes equal spheres 0.6435.

A distribution is given here as discrete diameters with number weights (a few DEM classes, or
a fine grid standing for a continuous PSD: ``number_grid``). Packing fraction only; nothing of
friction, shape or the container. Farr (2013) reports agreement with 3-D algorithms; ~0.01
against 3-D is the expectation (packing-notes).
"""

from __future__ import annotations

import heapq

import numpy as np
from scipy.special import ndtr, ndtri

GAP_FACTOR = 0.7654  # Farr & Groot (2009): equal spheres at 0.6435
MONOSIZED_RCP = 0.6435
DEFAULT_RODS = 20000
GRID_POINTS = 2000  # diameters standing for a continuous PSD (number_grid)
GRID_Z = 6.0  # the grid spans the volume quantiles Phi(-6)..Phi(6) of the (cut) PSD


def rod_lengths(diameters, number_weights, rods: int = DEFAULT_RODS) -> np.ndarray:
    """The ``rods`` chord lengths at the quantiles (k - 1/2)/rods of P(L), longest first.

    The cumulative rod distribution of discrete diameters D_i with number weights n_i is
    F(L) = sum_i n_i min(L, D_i)^2 / 2: between two neighbouring diameters it is A + B L^2, so each
    quantile inverts in closed form (no sampling error)."""
    d = np.asarray(diameters, float)
    n = np.asarray(number_weights, float)
    keep = n > 0
    d, n = d[keep], n[keep]
    if len(d) == 0 or np.any(d <= 0) or not np.all(np.isfinite(d)):
        raise ValueError("need positive diameters with positive weights")
    order = np.argsort(d)
    d, n = d[order], n[order]
    longer = np.cumsum(n[::-1])[::-1]  # weight of spheres with D >= d_j
    done = np.concatenate([[0.0], np.cumsum(n * d * d / 2.0)])[:-1]  # from spheres shorter than d_j
    # F at the upper end of segment j (L from d_{j-1} to d_j): done_j + longer_j d_j^2 / 2
    f_top = done + longer * d * d / 2.0
    total = f_top[-1]
    u = (np.arange(rods) + 0.5) / rods * total
    seg = np.searchsorted(f_top, u)  # the segment whose top first reaches u
    seg = np.minimum(seg, len(d) - 1)
    lengths = np.sqrt(2.0 * (u - done[seg]) / longer[seg])
    return np.sort(lengths)[::-1]


def pack_rods(lengths, gap_factor: float = GAP_FACTOR) -> float:
    """Steps 3-4 on rods sorted longest first: the packing fraction of the line."""
    lengths = np.asarray(lengths, float)
    f = gap_factor
    rods = lengths.tolist()  # Python floats: the loop below is the cost of every RCP number
    gaps = [-f * rods[0]]  # a max-heap by negation
    push, replace_largest = heapq.heappush, heapq.heapreplace
    for length in rods[1:]:
        # the largest gap g takes the rod: it leaves f L on one side (pushed in g's place, one
        # heap operation instead of a pop and a push) and the rest of g on the other
        g = -replace_largest(gaps, -f * length)
        push(gaps, -max(g - (1.0 + f) * length, f * length))
    total_rods = float(lengths.sum())
    return total_rods / (total_rods - float(np.sum(gaps)))


def rcp_fraction(diameters, number_weights, rods: int = DEFAULT_RODS) -> float:
    """phi_RCP of spheres of ``diameters`` in the proportions ``number_weights`` (by count)."""
    return pack_rods(rod_lengths(diameters, number_weights, rods))


def number_grid(psd, lo: float = 0.0, hi: float = 1.0, min_um: float = 0.0, points: int = GRID_POINTS):
    """A fine discrete stand-in for a PSD: diameters and number weights, the PSD cut to its volume
    quantiles [lo, hi] and to diameters >= min_um.

    The points sit at volume quantiles evenly spaced in the normal score z (dense in both tails,
    where a log-normal's fines are); each carries the volume of its z-interval, i.e. a number
    weight ~ volume / D^3. Works for any PSD with ``d_value`` (log-normal, table, one size)."""
    z_lo = -GRID_Z if lo <= 0 else float(ndtri(lo))
    z_hi = GRID_Z if hi >= 1 else float(ndtri(hi))
    z_edges = np.linspace(max(z_lo, -GRID_Z), min(z_hi, GRID_Z), points + 1)
    volume = np.diff(ndtr(z_edges))
    z_mid = 0.5 * (z_edges[:-1] + z_edges[1:])
    d = np.array([psd.d_value(float(ndtr(z)), "volume") for z in z_mid])
    keep = d >= min_um
    if not np.any(keep):
        raise ValueError(f"no particles above {min_um:g} um")
    return d[keep], volume[keep] / d[keep] ** 3


def mixture_grid(psds, mass_fractions, lo=0.0, hi=1.0, min_um=0.0, points: int = GRID_POINTS):
    """The number grid of a mixture by mass of powders (one material density: volume = mass),
    each powder cut the same way before mixing."""
    ds, ns = [], []
    w = np.asarray(mass_fractions, float)
    w = w / w.sum()
    for psd, wi in zip(psds, w):
        if wi <= 0:
            continue
        d, n = number_grid(psd, lo, hi, min_um, points)
        ns.append(wi * n / np.sum(n * d**3))  # the powder's solid volume made wi
        ds.append(d)
    return np.concatenate(ds), np.concatenate(ns)

