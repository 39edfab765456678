"""How fast the repose funnel empties: from the count of particles still above the orifice at
each settle chunk (the deck's ``PACKCLI funnel <step> <count>`` lines) to the time the middle
of the charge takes to pass, and the mass flow rate over that window.

The window is the charge from 20 % to 80 % through the orifice: before it the poured cloud is
still falling into the funnel, after it the last particles trickle from the cone's wall, so
the middle is the nearest to the steady discharge that Beverloo's law describes (in a large
pour the falling cloud's jet still drives it: docs/dem.md, The funnel's discharge), W = C rho_b sqrt(g)
(D - k d)^(5/2) (Beverloo, Leniger & van de Velde 1961, Chem. Eng. Sci. 15, 260: C ~ 0.58,
k ~ 1.4-1.5 for flat-bottomed orifices; Nedderman 1992, Statics and Kinematics of Granular
Materials, ch. 10). Rolling resistance and cohesion both slow it, by other amounts than they
steepen a heap or loosen a bed (README, the pair twin; benchmarks/pair_twin_joint.py).

Raw counts in, times in seconds out (funnel_discharge); the unit-free flow coefficient apart
(flow_coefficient). The run's time step, particle mass and sizes come from its meta.json
(dem/experiments/repose.py)."""

from __future__ import annotations

import numpy as np

from ..constants import GRAVITY
from .checks import Unphysical

WINDOW = (0.2, 0.8)  # fractions of the charge through the orifice between which the flow is timed
# Beverloo's law as Beverloo, Leniger & van de Velde (1961) fitted it: C, and k, the particle
# diameters lost at the orifice's edge (Nedderman 1992 quotes k = 1.4-1.5)
BEVERLOO_C = 0.58
BEVERLOO_K = 1.4
# One run's error of a flow coefficient, relative: a run holds one discharge and no estimator of
# its own scatter (a heap has its sectors, a bed its columns), so it carries the scatter between
# seeds, measured: 4.0-5.6 % of the mean over six seeds of each pure powder's funnel on the twins'
# case, with rolling 0.4 and with cohesion 2e4 + rolling 0.3 (5.1 % pooled, 20 degrees of
# freedom; benchmarks/seed_scatter.py, docs/results/flow-seed-scatter-*.csv)
ONE_RUN_RELATIVE_SD = 0.05


def first_crossing(t: np.ndarray, passed: np.ndarray, level: float) -> float:
    """The time the passed fraction first reaches ``level``, linear between the two records
    about it (a particle that bounces back above the orifice later does not move it)."""
    i = int(np.argmax(passed >= level))
    if i == 0:
        return float(t[0])
    f = (level - passed[i - 1]) / (passed[i] - passed[i - 1])
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def funnel_discharge(steps, in_funnel, *, total: int, dt: float, particle_mass: float, where: str) -> dict:
    """``discharge_s`` (the time from WINDOW[0] to WINDOW[1] of the charge through the orifice)
    and ``discharge_kg_s`` (the mass that passed in it over that time); {} when the record never
    reaches WINDOW[1] (a funnel that arched or had not emptied when the heap settled)."""
    steps, n = np.asarray(steps, float), np.asarray(in_funnel, float)
    if len(steps) == 0 or total <= 0:
        return {}
    if np.any(np.diff(steps) <= 0):
        raise Unphysical(f"{where}: the funnel record's steps do not increase")
    if np.any(n < 0) or np.any(n > total):
        raise Unphysical(f"{where}: the funnel record counts {int(n.max())} particles above the orifice of "
                         f"{total} inserted")
    t, passed = steps * dt, 1.0 - n / total
    lo, hi = WINDOW
    if passed.max() < hi:
        return {}
    span = first_crossing(t, passed, hi) - first_crossing(t, passed, lo)
    if not span > 0:
        raise Unphysical(f"{where}: the middle of the charge passed the orifice in no time ({span:g} s)")
    return {"discharge_s": span, "discharge_kg_s": (hi - lo) * total * particle_mass / span}


def flow_coefficient(rate_kg_s: float, *, solid_density: float, orifice_m: float, diameter_m: float) -> float:
    """The mass flow rate as Beverloo's law counts it on the solid's density: W / (rho_s sqrt(g)
    (D - k d)^(5/2)) = C x the flowing bulk packing fraction (about 0.58 x 0.6 = 0.35 for free-
    flowing grains). Unit-free, so a laboratory discharge timed in the same fixed-funnel test gives
    it too, from its own orifice, D50 and true density — though the DEM's orifice is 6-12 particles
    wide and the paper's (2.5 mm) over a hundred: k d is a sixth of D here, about one per cent there."""
    free = orifice_m - BEVERLOO_K * diameter_m
    if not free > 0:
        return float("nan")  # an orifice under 1.4 particles: Beverloo's law does not apply
    return float(rate_kg_s / (solid_density * np.sqrt(GRAVITY) * free**2.5))
