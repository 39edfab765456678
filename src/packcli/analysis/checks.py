"""Physical checks on a dump and on what is computed from it: no number comes out of a run whose
particles are not the ones rendered, not all there, not inside their container, or whose
packing fraction, Hausner ratio or angle cannot be.

A failed check is :class:`Unphysical` (a run's failure class ``unphysical``; for ``packcli
analyse`` a bad input, exit status 2), with what failed and by how much.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ReadError

# a packing fraction is a fraction of space; a Hausner ratio (tap / bulk) below 0.8 would be a bed
# that tapping loosened by a fifth (the DEM's segregating bimodal beds reach 0.97) and above 2.5
# one that tapping more than doubled in density (beyond the most cohesive powders); an angle of
# repose lies strictly between a flat layer and a wall
PF_RANGE = (0.0, 1.0)
HAUSNER_RANGE = (0.8, 2.5)
REPOSE_RANGE = (0.0, 90.0)
# a funnel's flow coefficient (analysis/discharge.py: ~0.35 for free-flowing grains) above 3
# would be more than twice what free fall from an arch one orifice wide delivers (~1.2 at an
# orifice of 8 particles)
FLOW_COEFFICIENT_RANGE = (0.0, 3.0)
RADIUS_TOLERANCE = 1e-6  # relative: dumps are written with 9 significant digits
WALL_TOLERANCE = 0.5  # radii a sphere may press into a wall or floor (Hertz overlaps stay below 0.05)


class Unphysical(ReadError):
    """What a dump holds, or a number computed from it, fails a physical check."""

    failure = "unphysical"


def check_population(ids, r, *, radii, expected: int, exact: bool, where: str):
    """Every particle once, with a radius the deck rendered, and as many as were inserted
    (``exact``) or at most that many (a funnel whose spill leaves the box)."""
    ids, r = np.asarray(ids), np.asarray(r, float)
    n = len(r)
    if n == 0:
        raise Unphysical(f"{where}: no particles in the dump ({expected} were inserted)")
    if len(np.unique(ids)) != n:
        raise Unphysical(f"{where}: {n - len(np.unique(ids))} particle ids appear more than once")
    if not np.all(r > 0):
        raise Unphysical(f"{where}: {int(np.sum(r <= 0))} particles have a radius <= 0")
    allowed = np.unique(np.asarray(radii, float))
    nearest = allowed[np.argmin(np.abs(r[:, None] - allowed[None, :]), axis=1)]
    off = np.abs(r - nearest) > RADIUS_TOLERANCE * nearest
    if off.any():
        bad = float(r[off][0])
        raise Unphysical(f"{where}: {int(off.sum())} particles have a radius the deck did not render "
                         f"(e.g. {bad:.4g} m; rendered: {', '.join(f'{x:.4g}' for x in allowed)} m)")
    if exact and n != expected or not exact and n > expected:
        raise Unphysical(f"{where}: {n} particles, but {expected} were inserted")


COMPOSITION_TOLERANCE = 0.02  # of the solid volume, beyond two particles of the class


def check_composition(share, wanted, grain, *, names, where: str):
    """The bed holds the mixture it was asked for: each size class's share of the solid volume
    (one material density: the mass fractions) within COMPOSITION_TOLERANCE plus two of its own
    particles (``grain``: one particle's share) of what was asked. LIGGGHTS' insert/pack can fall
    short and place the coarse particles and none of a fine class (measured: a 1:7 bed of the
    paper case in a cell four coarse diameters wide held 57 coarse spheres and no fine one)."""
    for name, got, want, g in zip(names, share, wanted, grain):
        if abs(got - want) > COMPOSITION_TOLERANCE + 2 * g:
            raise Unphysical(f"{where}: the bed holds {100 * got:.1f} % {name} by volume where the mixture asks for "
                             f"{100 * want:.1f} %: LIGGGHTS placed fewer particles than requested (a wider cell, "
                             "dem.fill container_diameters, gives the insertion room)")


def check_inside(x, y, z, r, *, kind: str, half_width: float, floor: float, top: float, where: str):
    """Every sphere inside its container: a cylinder of radius ``half_width`` about the z axis or
    a square cell of half side ``half_width`` (periodic: centres wrap into it), above ``floor``
    and below ``top``, each allowed to press WALL_TOLERANCE radii into a wall; or (``box``) the
    simulation box of a funnel run, centres inside it or within their radius beyond it."""
    x, y, z, r = (np.asarray(a, float) for a in (x, y, z, r))
    slack = WALL_TOLERANCE * r
    if kind == "cylinder":
        out_side = np.hypot(x, y) + r > half_width + slack
    elif kind == "periodic":
        # LIGGGHTS maps an atom back into a periodic cell only when it rebuilds the neighbour
        # lists, so a dump may hold centres up to half the skin (half the smallest diameter, the
        # decks' `neighbor`) beyond a side: found in frictionless runs, 2 of 2,227 at 1e-7 m out
        beyond = half_width + r
        out_side = (np.abs(x) > beyond) | (np.abs(y) > beyond)
    else:  # the box of a funnel run: LIGGGHTS removes a particle whose centre leaves it, but only
        # when it rebuilds the neighbour lists, as it maps a periodic one back: a centre may be up
        # to half the skin (within its radius) beyond the box (found: a sphere falling past the
        # plate's edge 3.8 um under the floor at the dump of a 33,000-sphere S heap)
        beyond = r
        out_side = ((np.abs(x) > half_width + beyond) | (np.abs(y) > half_width + beyond) | (z < floor - beyond)
                    | (z > top + beyond))
        slack = np.inf
    out = out_side | (z - r < floor - slack) | (z + r > top + slack)
    if out.any():
        i = int(np.argmax(out))
        raise Unphysical(f"{where}: {int(out.sum())} particles outside the container (e.g. at "
                         f"x={x[i]:.4g}, y={y[i]:.4g}, z={z[i]:.4g} m; container half-width {half_width:.4g} m, "
                         f"{floor:.4g} < z < {top:.4g} m)")


def check_value(name: str, value, lo: float, hi: float, where: str) -> float:
    """``value`` finite and strictly between ``lo`` and ``hi``."""
    x = float(value)
    if math.isnan(x):
        raise Unphysical(f"{where}: {name} could not be measured (a bed or heap too small for its estimator)")
    if not (math.isfinite(x) and lo < x < hi):
        raise Unphysical(f"{where}: {name} = {x:.4g} is not between {lo:g} and {hi:g}")
    return x
