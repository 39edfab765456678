"""Magnetic properties estimated from the packing fraction, eqs. (4)-(5) of the paper:

    Mr = f Ms           (magnetisation of the compact, f = packing fraction)
    Hc = (1 - f) Ms / 2 (the coercivity term, proportional to the non-magnetic volume)

Both are per unit Ms, so only ratios between mixtures mean anything.
"""

from __future__ import annotations

from dataclasses import dataclass


def magnetisation_ratio(f: float) -> float:
    """Mr / Ms, eq. (4)."""
    return f


def coercivity_ratio(f: float) -> float:
    """Hc / Ms, eq. (5)."""
    return 0.5 * (1.0 - f)


@dataclass
class MagneticChange:
    reference: str
    target: str
    f_reference: float
    f_target: float

    @property
    def magnetisation_change_percent(self) -> float:
        return 100.0 * (magnetisation_ratio(self.f_target) / magnetisation_ratio(self.f_reference) - 1.0)

    @property
    def coercivity_change_percent(self) -> float:
        return 100.0 * (coercivity_ratio(self.f_target) / coercivity_ratio(self.f_reference) - 1.0)


def magnetic_table(pf_by_mixture: dict[str, float], reference: str):
    """Rows of (mixture, f, Mr/Ms, Hc/Ms, change of Mr and Hc vs the reference, in %)."""
    f0 = pf_by_mixture[reference]
    rows = []
    for lab, f in pf_by_mixture.items():
        ch = MagneticChange(reference, lab, f0, f)
        rows.append(dict(mixture=lab, pf=f, mr_over_ms=magnetisation_ratio(f), hc_over_ms=coercivity_ratio(f),
                         mr_change_percent=ch.magnetisation_change_percent,
                         hc_change_percent=ch.coercivity_change_percent))
    return rows


def claim_check(claimed: float | None, computed: float, tol_percent: float = 1.0) -> str:
    """Plain words on whether a claimed percentage agrees with what the formula gives."""
    if claimed is None:
        return "no claim in the case"
    agree = abs(claimed - computed) <= tol_percent
    return (f"claimed {claimed:+.1f} %, eqs. (4)-(5) give {computed:+.1f} %: "
            + ("consistent" if agree else "does NOT match"))
