"""Container wall effect: the looser packing near the wall of a narrow container, as a
correction that can be put on any model with the option ``wall_mm=D`` (container diameter).

Benyahia & O'Neill, "Enhanced voidage correlations for packed beds of various particle shapes
and sizes", Particulate Science and Technology 23, 169 (2005), for spheres (sphericity 1):

    eps(D/d) = 0.1504 + 0.2024 + 1.0814 / (D/d + 0.1226)^2      (1.5 < D/d < 50, error ~5 %)

We use only its wall term, the excess voidage over an unbounded bed,
    delta_phi = -1.0814 / (D/d + 0.1226)^2,
and add it to the wrapped model's prediction, with d the Sauter mean diameter d32 of the
mixture. Below D/d = 1.5 the point is flagged out of range; above 50 the correlation was not
fitted, but the term is then below 4e-4 and the note says so.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..particles.psd import sauter_mean_diameter

D_OVER_D_MIN, D_OVER_D_MAX = 1.5, 50.0


def wall_packing_correction(D_over_d: float) -> float:
    """Change of the mean packing fraction caused by the wall (negative)."""
    return -1.0814 / (D_over_d + 0.1226) ** 2


@dataclass
class WallCorrected:
    model: object
    wall_mm: float

    @property
    def name(self) -> str:
        base = self.model.name
        sep = "," if ":" in base else ":"
        return f"{base}{sep}wall_mm={self.wall_mm:g}"

    def predict(self, case):
        pred = self.model.predict(case).copy()
        psds = [p.psd for p in case.powders.values()]
        from ..observables import OBSERVABLES

        ratio, notes, ok = [], [], []
        for r in pred.itertuples():
            if not OBSERVABLES[r.observable].is_packing_fraction:
                ratio.append(float("nan"))
                notes.append(r.note)
                ok.append(r.in_range)
                continue
            mx = case.mixtures[r.mixture]
            d32_mm = sauter_mean_diameter(psds, [mx.fraction(n) for n in case.powders]) / 1000.0
            q = self.wall_mm / d32_mm
            ratio.append(q)
            extra = ""
            if q < D_OVER_D_MIN:
                extra = f"D/d {q:.2g} < {D_OVER_D_MIN}"
            elif q > D_OVER_D_MAX:
                extra = f"D/d {q:.3g} > {D_OVER_D_MAX:g}: wall term {wall_packing_correction(q):.1e}"
            notes.append("; ".join(x for x in (r.note, extra) if x))
            ok.append(bool(r.in_range) and q >= D_OVER_D_MIN)
        pf = pred.observable.map(lambda o: OBSERVABLES[o].is_packing_fraction).astype(bool)
        pred.loc[pf, "value"] = [v + wall_packing_correction(q) for v, q in zip(pred.value[pf], [x for x, m in zip(ratio, pf) if m])]
        pred["D_over_d"] = ratio
        pred["note"] = notes
        pred["in_range"] = ok
        return pred
