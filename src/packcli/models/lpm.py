"""The linear packing model of Yu & Standish for mixtures of spheres.

A. B. Yu and N. Standish, "Estimation of the porosity of particle mixtures by a linear-mixture
packing model", Ind. Eng. Chem. Res. 30, 1372 (1991); interaction functions for spheres as in
A. B. Yu, R. P. Zou and N. Standish, Ind. Eng. Chem. Res. 35, 3730 (1996).

With components sorted by size and V_j = 1/phi_j the specific volume of component j packed
alone, the mixture's specific volume is V = max_i V_i^T, the largest of the "component i
dominant" values

    V_i^T = sum_{j smaller} V_j [1 - f(d_j/d_i)] X_j        (fines filling the voids of i)
          + V_i X_i
          + sum_{j larger} [V_j - (V_j - 1) g(d_i/d_j)] X_j  (coarse bodies in a bed of i)

with solid-volume fractions X_j and the interaction functions

    f(r) = (1 - r)^a1 + b1 r (1 - r)^c1,   g(r) = (1 - r)^a2 + b2 r (1 - r)^c2.

Default exponents (f: 3.33, 2.81, 2.77; g: 1.97, 0.36, 3.67) are those quoted for spheres in
Yu, Zou & Standish (1996) as we have them; they are model options (f=a,b,c and g=a,b,c) so a
user can set the values of another fit. The limits do not depend on them: r -> 0 gives Furnas's
two branches V = V_L X_L and V = V_S X_S + X_L; r = 1 gives V = sum V_j X_j.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .base import predictions
from .classes import build_classes, calibrate_per_powder, pure_packing_fractions

F_DEFAULT = (3.33, 2.81, 2.77)
G_DEFAULT = (1.97, 0.36, 3.67)


def interaction(r, a, b, c):
    r = np.asarray(r, float)
    return (1 - r) ** a + b * r * (1 - r) ** c


def lpm_packing_fraction(d, x, phi_mono, f=F_DEFAULT, g=G_DEFAULT) -> float:
    """Packing fraction of a mixture: diameters ``d``, solid-volume fractions ``x`` (any
    order), packing fraction of each class alone ``phi_mono``."""
    d, x, V = np.asarray(d, float), np.asarray(x, float), 1.0 / np.asarray(phi_mono, float)
    x = x / x.sum()
    best = 0.0
    for i in range(len(d)):
        if x[i] <= 0:
            continue
        vt = V[i] * x[i]
        for j in range(len(d)):
            if j == i or x[j] <= 0:
                continue
            if d[j] <= d[i]:  # j is the finer: it fills the voids of i
                vt += V[j] * (1 - interaction(d[j] / d[i], *f)) * x[j]
            else:  # j is the coarser: a solid body in a bed of i
                vt += (V[j] - (V[j] - 1) * interaction(d[i] / d[j], *g)) * x[j]
        best = max(best, vt)
    return 1.0 / best


@dataclass
class LPMModel:
    observable: str = "tap_pf"
    pure: str = "measured"
    classes: int = 1
    f: tuple = field(default=F_DEFAULT)
    g: tuple = field(default=G_DEFAULT)

    OPTIONS = {"observable": ("tap_pf", "bulk_pf"), "pure": ("measured", "spheres"), "classes": "int:1:12",
               "f": "triple:0:20", "g": "triple:0:20"}

    def __post_init__(self):
        # f and g are fractions (of the voids a fine class fills, of the bed a coarse body
        # displaces): they must stay between 0 and 1 at every size ratio r
        r = np.linspace(0.0, 1.0, 201)
        for key, abc in (("f", self.f), ("g", self.g)):
            vals = interaction(r, *abc)
            if not np.all(np.isfinite(vals)) or vals.min() < 0 or vals.max() > 1 + 1e-9:
                from ..errors import InputError

                raise InputError(f"lpm: {key}={'/'.join(f'{x:g}' for x in abc)} makes the interaction function leave "
                                 f"0..1 (it reaches {vals.max():.3g} at r = {r[int(np.argmax(vals))]:.2f})",
                                 field="--model")

    @property
    def name(self) -> str:
        parts = [f"{k}={v}" for k, v, d in (("observable", self.observable, "tap_pf"), ("pure", self.pure, "measured"),
                                             ("classes", self.classes, 1)) if v != d]
        parts += [f"{k}={'/'.join(f'{x:g}' for x in v)}" for k, v, d in (("f", self.f, F_DEFAULT), ("g", self.g, G_DEFAULT))
                  if tuple(v) != d]
        return "lpm" + (":" + ",".join(parts) if parts else "")

    def predict(self, case):
        cs = build_classes(case, self.classes)
        pure = pure_packing_fractions(case, self.observable, self.pure)
        if self.classes == 1:
            phi = np.array([pure[p] for p in cs.powder])
        else:
            phi = calibrate_per_powder(cs, pure, lambda d, y, p: lpm_packing_fraction(d, y, p, self.f, self.g),
                                       0.05, 0.99, "the monosized packing fraction")
        recs = []
        for lab, mx in case.mixtures.items():
            anchored = self.pure == "measured" and max(mx.mass_fractions.values()) == 1.0
            recs.append(dict(mixture=lab, observable=self.observable,
                             value=lpm_packing_fraction(cs.diameters_um, cs.fractions(mx), phi, self.f, self.g),
                             anchored=anchored, note="anchored to the pure powder" if anchored else ""))
        return predictions(recs)
