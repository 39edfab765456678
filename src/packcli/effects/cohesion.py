"""Cohesion between particles: simplified JKR (LIGGGHTS ``cohesion sjkr``), a normal attraction
F = k A over the contact area A, k the cohesion energy density in J/m3. Fines are the more
cohesive (the paper, section 3: "the smaller the particles, the higher the surface energy");
cohesion loosens a poured packing, raises the Hausner ratio and the angle of repose, and can arch
a funnel. The energy density is the deck's as given (no Bond-number scaling with size_scale).
Fragment: templates/fragments/cohesion.lmp.j2 (shared with wall adhesion: one property, two sides)."""

from .base import Effect, Parameter


class Cohesion(Effect):
    def contact_terms(self, values):
        return {"attraction": "sjkr"}

    def pair_values(self, values):
        return {"cohesionEnergyDensity": (values["cohesion_energy_density"], None)}


COHESION = Cohesion(
    name="cohesion",
    description="van der Waals / surface-energy attraction between particles (SJKR)",
    moves=("bulk_pf", "tap_pf", "repose_deg", "flow_coefficient"),
    parameters=(Parameter("cohesion_energy_density", "J/m3", 0.0, 1e6, 5e4,
                          "SJKR cohesion energy density between particles"),),
    fragment="cohesion",
    case_keys={"cohesion_energy_density": "cohesion_energy_density"},
)
