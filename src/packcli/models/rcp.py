"""Random close packing of the case's size distributions (Farr & Groot 2009, particles/rcp.py):
the geometric ceiling of a packing fraction, what hard frictionless spheres of exactly these
sizes would reach. Compared with the tapped packing fraction (``tap_pf``), like Desmond's model;
a measured PF below it is the share that contact physics (friction, cohesion) and shape must
explain.

Options:
    cut=10/90        each powder's PSD cut to these volume percentiles (the DEM's D10-D90: 10/90)
    min_um=5         ... and to diameters of at least this many micrometres
    classes=default  the DEM's class set of a resolution (quick/default/fine) or K classes per
                     powder (an integer) instead of the PSD: what the DEM's spheres could reach
    rods=20000       rods of the 1-D packing (its convergence is tested)
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from ..particles.rcp import DEFAULT_RODS, mixture_grid, rcp_fraction
from .base import predictions

CLASS_SETS = ("quick", "default", "fine")
MAX_CLASSES = 50


@dataclass
class RCPModel:
    cut: tuple | None = None  # volume percentiles (low, high)
    min_um: float = 0.0
    classes: str | None = None  # a resolution name or an integer K (as text)
    rods: int = DEFAULT_RODS

    OPTIONS = {"cut": "pair:0:100", "min_um": "float:0:100000", "classes": None, "rods": "int:500:500000"}

    def __post_init__(self):
        if self.classes is not None and self.classes not in CLASS_SETS:
            if not (self.classes.isdigit() and 1 <= int(self.classes) <= MAX_CLASSES):
                raise InputError(f"rcp: classes must be one of {', '.join(CLASS_SETS)} or a whole number of classes "
                                 f"per powder 1-{MAX_CLASSES} (got {self.classes!r})", field="--model")
        if self.classes is not None and (self.cut is not None or self.min_um):
            raise InputError("rcp: classes= is a class set of its own; cut= and min_um= apply to the PSD only",
                             field="--model")

    @property
    def name(self) -> str:
        parts = []
        if self.cut is not None:
            parts.append(f"cut={self.cut[0]:g}/{self.cut[1]:g}")
        if self.min_um:
            parts.append(f"min_um={self.min_um:g}")
        if self.classes is not None:
            parts.append(f"classes={self.classes}")
        if self.rods != DEFAULT_RODS:
            parts.append(f"rods={self.rods}")
        return "rcp" + (":" + ",".join(parts) if parts else "")

    def sizes(self, case, label: str):
        """(diameters in um, number weights) of one mixture as this model packs it."""
        mix = case.mixtures[label]
        if self.classes is None:
            lo, hi = (0.0, 1.0) if self.cut is None else (self.cut[0] / 100.0, self.cut[1] / 100.0)
            names = list(case.powders)
            try:
                return mixture_grid([case.powders[n].psd for n in names], [mix.fraction(n) for n in names],
                                    lo, hi, self.min_um)
            except ValueError as e:
                raise InputError(f"rcp: {e}", field="--model") from None
        from ..dem.setup import class_sizes, particle_classes, resolution_classes

        if self.classes in CLASS_SETS:
            cls = resolution_classes(case, label, self.classes)
        else:
            cls = particle_classes(case, label, case.dem, int(self.classes))
        return class_sizes(cls, case.dem.size_scale)

    def predict(self, case):
        recs = []
        for label in case.mixtures:
            d, n = self.sizes(case, label)
            phi = rcp_fraction(d, n, self.rods)
            what = (f"{len(d)} classes" if self.classes is not None else
                    "full PSD" if self.cut is None and not self.min_um else "cut PSD")
            recs.append(dict(mixture=label, observable="tap_pf", value=phi, note=f"Farr-Groot RCP, {what}"))
        return predictions(recs)
