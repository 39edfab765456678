"""What the binary/multi-component packing models (LPM, CPM) share: the size classes of each
powder, their volume fractions in a mixture, and the packing fraction of each pure powder that
the models are anchored to.

One material density throughout, so mass fractions are solid-volume fractions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import InputError
from ..particles.psd import characteristic_diameter, size_classes

# Monosized random packings of equal spheres, used with pure=spheres when the pure powders were
# not measured: tapped/close 0.64 (Scott & Kilgour, J. Phys. D 2, 863 (1969): 0.637), poured/loose
# 0.60 (Scott, Nature 188, 908 (1960): "loose random packing" 0.60).
SPHERE_PACKING = {"tap_pf": 0.64, "bulk_pf": 0.60}


@dataclass
class ClassSet:
    diameters_um: np.ndarray  # every class of every powder
    powder: list[str]  # the powder each class belongs to
    within: np.ndarray  # volume fraction of the class within its powder

    def fractions(self, mixture) -> np.ndarray:
        """Solid-volume fraction of each class in a mixture."""
        return np.array([mixture.fraction(p) * w for p, w in zip(self.powder, self.within)])

    def of(self, powder: str) -> np.ndarray:
        return np.array([p == powder for p in self.powder])


def build_classes(case, classes: int) -> ClassSet:
    d, owner, within = [], [], []
    for p in case.powders.values():
        if classes == 1:
            dd, ww = np.array([characteristic_diameter(p.psd, p.fit)]), np.array([1.0])
        else:
            dd, ww = size_classes(p.psd, classes)
        d.extend(dd)
        within.extend(ww)
        owner.extend([p.name] * len(dd))
    return ClassSet(np.array(d), owner, np.array(within))


def pure_packing_fractions(case, observable: str, pure: str) -> dict[str, float]:
    """Packing fraction of each powder alone: measured on the pure powder, or the monosized
    sphere value."""
    if pure == "spheres":
        if observable not in SPHERE_PACKING:
            raise InputError(f"no monosized sphere value for {observable}", field="--model")
        return {p: SPHERE_PACKING[observable] for p in case.powders}
    m = case.measurements
    out = {}
    for name in case.powders:
        pure_mix = [lab for lab, mx in case.mixtures.items() if mx.fraction(name) == 1.0]
        rows = m[(m.observable == observable) & m.mixture.isin(pure_mix)]
        if rows.empty:
            raise InputError(f"needs a measured {observable} of pure powder {name} (a mixture with only {name}); "
                             f"or use pure=spheres", field="--model")
        out[name] = float(rows.value.iloc[0])
    return out


def calibrate_per_powder(cs: ClassSet, pure_pf: dict[str, float], packing, lo: float, hi: float,
                         what: str) -> np.ndarray:
    """Find one class parameter per powder (a monosized PF or a residual packing density) so
    that the model's prediction for the pure powder equals its packing fraction.

    ``packing(d, y, params)`` is the model; with one class per powder the answer is closed-form
    and the caller does not come here.
    """
    params = np.zeros(len(cs.diameters_um))
    for name, target in pure_pf.items():
        sel = cs.of(name)
        d, y = cs.diameters_um[sel], cs.within[sel]

        def miss(x):
            return packing(d, y, np.full(len(d), x)) - target

        try:
            params[sel] = brentq(miss, lo, hi, xtol=1e-10)
        except ValueError:
            raise InputError(f"cannot anchor {what} of powder {name}'s size classes to its packing "
                             f"fraction {target:.4f}: use fewer classes", field="--model") from None
    return params
