"""De Larrard's compressible packing model (CPM).

F. de Larrard, Concrete Mixture Proportioning: A Scientific Approach, E & FN Spon (1999), ch. 1;
T. Sedran and F. de Larrard, "Optimization of self compacting concrete thanks to packing model"
(1999) for the compaction indices.

Classes sorted coarse to fine, d_1 >= d_2 >= ...; y_i solid-volume fractions; beta_i the residual
(virtual) packing density of class i alone. The virtual packing density with class i dominant:

    gamma_i = beta_i / (1 - sum_{j<i} [1 - beta_i + b_ij beta_i (1 - 1/beta_j)] y_j
                          - sum_{j>i} [1 - a_ij beta_i / beta_j] y_j)

with the loosening effect of finer j on coarser i, a_ij = sqrt(1 - (1 - d_j/d_i)^1.02), and the
wall effect of coarser j on finer i, b_ij = 1 - (1 - d_i/d_j)^1.50; gamma = min_i gamma_i.
The actual packing density Phi follows from the compaction index K:

    K = sum_i (y_i / beta_i) / (1/Phi - 1/gamma_i)

K is the link to the experiment: poured 4.1, rodded 4.5, vibrated 4.75, vibrated and pressed
(10 kPa) 9 (de Larrard 1999, table 1.1). A pure monosized class gives Phi = beta K / (1 + K), so
beta of each powder is anchored to its measured packing fraction: beta = phi (1 + K) / K.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .base import predictions
from .classes import build_classes, calibrate_per_powder, pure_packing_fractions

# de Larrard (1999), table 1.1: compaction index of a placing process
COMPACTION_INDEX = {"poured": 4.1, "rodded": 4.5, "vibrated": 4.75, "vibrated_pressed": 9.0}
DEFAULT_K = {"bulk_pf": COMPACTION_INDEX["poured"], "tap_pf": COMPACTION_INDEX["vibrated"]}


def loosening(d_fine, d_coarse):
    """a_ij: how a finer class j loosens a bed of coarser class i (1 at equal size, 0 when tiny)."""
    return np.sqrt(1 - (1 - d_fine / d_coarse) ** 1.02)


def wall_effect(d_fine, d_coarse):
    """b_ij: how a coarser class j disturbs a bed of finer class i at its surface."""
    return 1 - (1 - d_fine / d_coarse) ** 1.50


def virtual_packing(d, y, beta):
    """gamma_i for every class (any order of input)."""
    d, y, beta = (np.asarray(a, float) for a in (d, y, beta))
    y = y / y.sum()
    gam = np.full(len(d), np.inf)
    for i in range(len(d)):
        s = 0.0
        for j in range(len(d)):
            if j == i or y[j] <= 0:
                continue
            if d[j] > d[i]:  # coarser j: wall effect on i
                s += (1 - beta[i] + wall_effect(d[i], d[j]) * beta[i] * (1 - 1 / beta[j])) * y[j]
            else:  # finer (or equal) j: loosening of i
                s += (1 - loosening(d[j], d[i]) * beta[i] / beta[j]) * y[j]
        gam[i] = beta[i] / (1 - s)
    return gam


def cpm_packing_fraction(d, y, beta, K: float) -> float:
    """Actual packing density Phi for compaction index K."""
    d, y, beta = (np.asarray(a, float) for a in (d, y, beta))
    y = y / y.sum()
    keep = y > 0
    d, y, beta = d[keep], y[keep], beta[keep]
    gam = virtual_packing(d, y, beta)
    gmin = gam.min()

    def k_of(phi):
        return float(np.sum((y / beta) / (1 / phi - 1 / gam))) - K

    # k_of rises from ~0 at phi -> 0 to +inf at phi -> min(gamma)
    return brentq(k_of, 1e-6, gmin * (1 - 1e-12), xtol=1e-12)


@dataclass
class CPMModel:
    observable: str = "tap_pf"
    pure: str = "measured"
    classes: int = 1
    K: float | None = None  # compaction index; None = by observable (DEFAULT_K)

    OPTIONS = {"observable": ("tap_pf", "bulk_pf"), "pure": ("measured", "spheres"), "classes": "int:1:12",
               "K": "float:0.5:50"}

    @property
    def compaction_index(self) -> float:
        return self.K if self.K is not None else DEFAULT_K[self.observable]

    @property
    def name(self) -> str:
        parts = [f"{k}={v}" for k, v, d in (("observable", self.observable, "tap_pf"), ("pure", self.pure, "measured"),
                                             ("classes", self.classes, 1)) if v != d]
        if self.K is not None:
            parts.append(f"K={self.K:g}")
        return "cpm" + (":" + ",".join(parts) if parts else "")

    def predict(self, case):
        K = self.compaction_index
        cs = build_classes(case, self.classes)
        pure = pure_packing_fractions(case, self.observable, self.pure)
        if self.classes == 1:
            beta = np.array([pure[p] * (1 + K) / K for p in cs.powder])
        else:
            beta = calibrate_per_powder(cs, pure, lambda d, y, b: cpm_packing_fraction(d, y, b, K),
                                        0.05, 0.9999, "the residual packing density")
        recs = []
        for lab, mx in case.mixtures.items():
            anchored = self.pure == "measured" and max(mx.mass_fractions.values()) == 1.0
            phi = cpm_packing_fraction(cs.diameters_um, cs.fractions(mx), beta, K)
            notes = (["anchored to the pure powder"] if anchored else []) + ([] if np.all(beta < 1) else ["beta >= 1"])
            recs.append(dict(mixture=lab, observable=self.observable, value=phi, in_range=bool(np.all(beta < 1)),
                             anchored=anchored, note="; ".join(notes)))
        return predictions(recs)
