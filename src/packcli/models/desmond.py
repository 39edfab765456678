"""Desmond's packing model, eq. (1) of the paper and Desmond & Weeks, PRE 90, 022204 (2014):

    phi_RCP = phi*_RCP + c1 * delta + c2 * S * delta^2

with delta the polydispersity and S the skewness of the number-weighted radius distribution.
Two routes for (delta, S): computed from the case's PSDs (``moments=psd``) or taken from a
tabulated moments file such as the paper's Table 3 (``moments=table``).

The prediction is a random-close-packing fraction, so it is compared with the *tapped* packing
fraction (``tap_pf``), as the paper does. Points with delta above the fit range of the constants
(``delta_max``) are flagged: the formula is a fit, not a law, and extrapolates badly.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from ..particles.psd import radius_moments
from .base import predictions


def desmond_packing_fraction(delta: float, skewness: float, phi_star: float, c1: float, c2: float) -> float:
    """Eq. (1): phi = phi* + c1 delta + c2 S delta^2."""
    return phi_star + c1 * delta + c2 * skewness * delta * delta


def mixture_moments_from_psd(case):
    """(mean radius, delta, S) of each mixture from the powders' PSDs, number-weighted."""
    psds = [p.psd for p in case.powders.values()]
    return {lab: radius_moments(psds, [m.fraction(n) for n in case.powders]) for lab, m in case.mixtures.items()}


@dataclass
class DesmondModel:
    moments: str = "psd"  # "psd" or "table"
    constants: str | None = None  # a constant-set name of the case; None = the case default

    OPTIONS = {"moments": ("psd", "table"), "constants": None}

    @property
    def name(self) -> str:
        parts = []
        if self.moments != "psd":
            parts.append(f"moments={self.moments}")
        if self.constants:
            parts.append(f"constants={self.constants}")
        return "desmond" + (":" + ",".join(parts) if parts else "")

    def predict(self, case):
        cname = self.constants or case.desmond_default
        if cname is None or cname not in case.desmond_constants:
            known = ", ".join(case.desmond_constants) or "none"
            raise InputError(f"no Desmond constant set {cname!r} in the case (sets: {known})",
                             file=str(case.file), field="models.desmond.constant_sets")
        k = case.desmond_constants[cname]
        if self.moments == "table":
            if case.moments_table is None:
                raise InputError("moments=table needs a tabulated moments file",
                                 file=str(case.file), field="models.desmond.moments_table")
            rows = {r.mixture: (r.mean_radius_um, r.polydispersity, r.skewness)
                    for r in case.moments_table.itertuples()}
        else:
            rows = {lab: (m.mean_radius_um, m.polydispersity, m.skewness)
                    for lab, m in mixture_moments_from_psd(case).items()}
        recs = []
        for lab in case.mixtures:
            if lab not in rows:
                continue
            r, delta, skew = rows[lab]
            phi = desmond_packing_fraction(delta, skew, k.phi_star, k.c1, k.c2)
            ok = delta <= k.delta_max
            notes = [] if ok else [f"delta {delta:.2f} > {k.delta_max:g}"]
            if not 0.0 < phi < 1.0:
                ok = False
                notes.append("unphysical PF")
            recs.append(dict(mixture=lab, observable="tap_pf", value=phi, in_range=ok, note="; ".join(notes),
                             mean_radius_um=r, polydispersity=delta, skewness=skew))
        return predictions(recs)
