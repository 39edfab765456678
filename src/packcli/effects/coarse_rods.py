"""Rods in the coarse tail only: the coarsest size class of the coarsest powder as rods (shape's
rods: 2-3 overlapping spheres of the volume of the sphere they replace, effects/shape.py), the
rest of that powder spheres. The paper's L powder is mostly spherical, with "particles with long
shapes sometimes observed" and long rods among its ~200 um coarse particles (section 3, Fig. 1);
``shape`` makes all of it rods. With one size class per powder the coarsest class is the whole
powder, and this is ``shape``; with ``psd_width``'s k equal-volume classes it is the coarsest
1/k of the powder's mass. The parameter is the rods' aspect ratio, 1 (off) to 3.
"""

from __future__ import annotations

from .base import Effect, Parameter
from .shape import coarsest_powder, rod_spheres


class CoarseRods(Effect):
    def is_on(self, values):
        return values["aspect_ratio"] > 1.0

    def particle_shapes(self, values, classes, case):
        coarse = coarsest_powder(case)
        own = [i for i, c in enumerate(classes) if c.powder == coarse]
        if not own:  # a mixture without the coarse powder (the paper's 8:0)
            return {}
        i = max(own, key=lambda k: classes[k].diameter_m)
        return {i: rod_spheres(values["aspect_ratio"], classes[i].diameter_m)}


COARSE_RODS = CoarseRods(
    name="coarse_rods",
    description="the coarsest size class of the coarsest powder as rods of 2-3 overlapping spheres, the rest spheres",
    moves=("repose_deg", "bulk_pf", "tap_pf"),
    parameters=(Parameter("aspect_ratio", "1", 1.0, 3.0, 2.0, "length over width of the coarse class's rods",
                          off=1.0),),
)
