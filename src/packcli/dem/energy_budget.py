"""The kinetic energy a run's powder can physically have, stage by stage: more is energy the
integration made, and the run is ``exploded``.

Every deck inserts its powder at rest in a region above the floor; the walls do not move and
contacts only dissipate, so gravity can give the powder at most its potential energy above the
bottom of the box, M g (z_insert_top - z_box_bottom), and each tap adds the ½ M v² its impact
speed gives the bed (M g times the stroke). The translational kinetic energy of any stage is
below the sum of what it was given up to then. The mass bound is the deck's insertion target
(``mass_in_region``) plus one heaviest particle: insert/pack stops at the target (measured on 32
poured beds of the paper case: 0.993-1.002 of it), and MASS_MARGIN covers the rest.

The bound is rigorous, not tight: a tapped bed holds at most its own potential energy, a small
part of the pour's (6 % for the bed below). A bed of the paper case that gained energy tap after
tap (3g's rods with EEPA adhesion, 1:7: docs/results/paper-3g-adhesion-beds.csv) crossed it late
in its 56th tap, at 2.5e-5 J against 2.4e-5; the old limit, 100 x the bed lifted through the
whole box, was 5.9e-3 J there and never fired.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ..constants import GRAVITY

MASS_MARGIN = 1.02  # on the insertion target (measured overshoot at most 0.22 %)
_TAP_STAGE = re.compile(r"^tap(\d+)$")


@dataclass(frozen=True)
class EnergyBudget:
    poured_j: float  # M g (top of the insertion region - bottom of the box)
    per_tap_j: float = 0.0  # ½ M v² of one tap's impact

    def taps_before_end_of(self, stage: str) -> int:
        """How many taps had struck by the end of ``stage`` (tapN: N; any other stage: none)."""
        m = _TAP_STAGE.match(stage)
        return int(m.group(1)) if m else 0

    def limit(self, stage: str) -> float:
        return self.poured_j + self.taps_before_end_of(stage) * self.per_tap_j

    def excess(self, stage: str, ke: float) -> str | None:
        """Why ``ke`` (J, translational) in ``stage`` is more than the powder can have, or None."""
        limit = self.limit(stage)
        if not ke > limit:
            return None
        taps = self.taps_before_end_of(stage) if self.per_tap_j else 0
        given = "its potential energy as inserted" + (f" plus what {taps} taps put in" if taps else "")
        return (f"kinetic energy {ke:.3g} J in stage {stage} is more than the {limit:.3g} J the powder can have "
                f"({given}): energy the integration made, not the physics")


NO_BUDGET = EnergyBudget(math.inf)  # a run nothing is read from (the speed probe)


def energy_budget(geometry: dict, protocol: dict, heaviest_particle_kg: float) -> EnergyBudget:
    """The budget of a run from its rendered geometry and protocol (meta.json's)."""
    mass = MASS_MARGIN * float(geometry["solid_mass_kg"]) + float(heaviest_particle_kg)
    drop = float(geometry["insert_z_hi_m"]) - float(geometry["box_z_lo_m"])
    stroke = float(protocol.get("tap_height_m", 0.0)) if protocol.get("taps") else 0.0
    return EnergyBudget(mass * GRAVITY * drop, mass * GRAVITY * stroke)


def energy_budget_of_meta(meta: dict) -> EnergyBudget:
    """The budget of a rendered run from its meta.json (classes' volume-equivalent diameters and
    the geometry's solid mass over its volume as the density)."""
    g = meta["geometry"]
    density = float(g["solid_mass_kg"]) / float(g["solid_volume_m3"])
    d_max = max(float(c["diameter_m"]) for c in meta["classes"])
    return energy_budget(g, meta.get("protocol") or {}, math.pi / 6 * d_max**3 * density)
