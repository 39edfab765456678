"""Size classes that stand for a powder's PSD in a DEM run, and what they cost: in random close
packing (particles/rcp.py) and in particles.

Two rules split a PSD cut to its volume quantiles [lo, hi] into k classes:

* ``volume``: k classes of equal volume, each represented by its own volume median (the DEM's
  rule so far: cheap, since no class sits at the fine end of its bin);
* ``log``: k bins of equal width in ln D over the cut, each class keeping its bin's volume *and*
  particle count (diameter = the cube root of the bin's number mean of D^3), so the fine tail gets
  classes of its own (Ogarko & Luding, Soft Matter 9, 9530 (2013): a few classes that keep the
  moments of a PSD reproduce its jamming density; packing-notes).

Measured on the paper's powders (benchmarks/class_sets.py): keeping the coarse tail (hi = 0.999)
costs nothing and gains ~1 point of RCP; the fines are the cost (a bed's particle count grows as
1/d^3 and the time step shrinks with the smallest d). Cost here is relative particle-steps of one
bed volume: particles per unit solid volume / the smallest diameter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .psd import size_classes
from .rcp import number_grid, rcp_fraction

RULES = ("volume", "log")


def class_set(psd, k: int, lo: float, hi: float, rule: str = "volume"):
    """(diameters in um, volume fractions) of ``k`` classes of ``psd`` cut to volume quantiles
    [lo, hi] by ``rule``. Empty bins (a narrow PSD) are dropped, so fewer may come back."""
    if rule not in RULES:
        raise ValueError(f"unknown class rule {rule!r}")
    if rule == "volume":
        return size_classes(psd, k, lo, hi)
    d, n = number_grid(psd, lo, hi)
    v = n * d**3
    if d.max() / d.min() < 1 + 1e-9:  # one size
        return np.array([float(d[0])]), np.array([1.0])
    edges = np.linspace(np.log(d.min()), np.log(d.max()), k + 1)
    which = np.clip(np.searchsorted(edges, np.log(d), side="right") - 1, 0, k - 1)
    diam, vol = [], []
    for i in range(k):
        sel = which == i
        if v[sel].sum() > 0:
            diam.append(float((v[sel].sum() / n[sel].sum()) ** (1.0 / 3.0)))
            vol.append(float(v[sel].sum()))
    vol = np.array(vol)
    return np.array(diam), vol / vol.sum()


def class_cost(diameters, volume_fractions) -> float:
    """Relative particle-steps of one bed volume: particles per um^3 of solid / smallest d (um)."""
    d = np.asarray(diameters, float)
    w = np.asarray(volume_fractions, float)
    return float(np.sum(w / (np.pi / 6.0 * d**3)) / d.min())


@dataclass(frozen=True)
class ClassChoice:
    rule: str
    k: int
    lo: float
    hi: float
    diameters_um: tuple
    volume_fractions: tuple
    rcp: float  # of the class set
    rcp_psd: float  # of the whole PSD
    cost: float

    @property
    def rcp_error(self) -> float:
        return self.rcp_psd - self.rcp


def evaluate(psd, k, lo, hi, rule, rcp_psd=None) -> ClassChoice:
    d, w = class_set(psd, k, lo, hi, rule)
    full = rcp_psd if rcp_psd is not None else rcp_fraction(*number_grid(psd))
    return ClassChoice(rule, len(d), lo, hi, tuple(float(x) for x in d), tuple(float(x) for x in w),
                       rcp_fraction(d, w / d**3), full, class_cost(d, w))


CUTS_LO = (0.1, 0.05, 0.02, 0.01, 0.005, 0.002)
CUTS_HI = (0.9, 0.99, 0.999)


def class_sets(psd, max_k: int = 12) -> list:
    """Every class set of ``psd`` (both rules, the cuts above, 1..max_k classes), evaluated: what
    choose_classes picks from, kept so that several error targets need one evaluation."""
    full = rcp_fraction(*number_grid(psd))
    return [evaluate(psd, k, lo, hi, rule, full)
            for rule in RULES for lo in CUTS_LO for hi in CUTS_HI for k in range(1, max_k + 1)]


def cheapest_within(sets, max_error: float) -> ClassChoice:
    """The cheapest of ``sets`` whose RCP is within ``max_error`` of the whole PSD's; ValueError
    with the closest one if none is."""
    best, closest = None, None
    for c in sets:
        if closest is None or c.rcp_error < closest.rcp_error:
            closest = c
        if c.rcp_error <= max_error and (best is None or c.cost < best.cost):
            best = c
    if best is None:
        raise ValueError(f"no class set of up to {max(c.k for c in sets)} classes comes within {max_error:g} of the "
                         f"PSD's RCP {closest.rcp_psd:.4f} (closest: {closest.rcp:.4f}, {closest.k} {closest.rule} "
                         f"classes {closest.lo:g}-{closest.hi:g})")
    return best


def choose_classes(psd, max_error: float, max_k: int = 12) -> ClassChoice:
    """The cheapest class set (over both rules, the cuts above and 1..max_k classes) whose RCP is
    within ``max_error`` of the whole PSD's; ValueError with the closest one if none is."""
    return cheapest_within(class_sets(psd, max_k), max_error)
