"""Particle-wall contact different from particle-particle: wall friction and wall adhesion (the
paper, section 3: fines "easily stick to the inner wall of the cylinder" and leave pores along
it). Both move the packing of a narrow container; wall adhesion sets the wall side of the SJKR
cohesion property (fragment cohesion.lmp.j2, shared with particle cohesion). Without a wall
friction of its own a wall has the particles' friction."""

from .base import Effect, Parameter


class WallFriction(Effect):
    def is_on(self, values):
        return True  # a coefficient of 0 is a frictionless wall, not no wall friction

    def current_value(self, settings, parameter):
        values = settings.effect_values().get(self.name)
        return float(values[parameter]) if values else settings.contact.friction  # walls as the particles

    def pair_values(self, values):
        return {"coefficientFriction": (None, values["coefficient"])}


class WallAdhesion(Effect):
    def contact_terms(self, values):
        return {"attraction": "sjkr"}

    def pair_values(self, values):
        return {"cohesionEnergyDensity": (None, values["cohesion_energy_density"])}


WALL_FRICTION = WallFriction(
    name="wall_friction",
    description="sliding friction between particles and the container or funnel walls",
    moves=("bulk_pf", "tap_pf", "repose_deg"),
    parameters=(Parameter("coefficient", "1", 0.0, 2.0, 1.0, "particle-wall sliding friction coefficient"),),
    case_keys={"wall_friction": "coefficient"},
)

WALL_ADHESION = WallAdhesion(
    name="wall_adhesion",
    description="adhesion of particles to the walls (SJKR on particle-wall contacts)",
    moves=("bulk_pf", "tap_pf"),
    parameters=(Parameter("cohesion_energy_density", "J/m3", 0.0, 1e6, 5e4,
                          "SJKR cohesion energy density between particles and walls"),),
    fragment="cohesion",
    case_keys={"wall_cohesion_energy_density": "cohesion_energy_density"},
)
