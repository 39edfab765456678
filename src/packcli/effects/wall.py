"""Particle-wall contact different from particle-particle: wall friction, wall rolling resistance
and wall adhesion (the paper, section 3: fines "easily stick to the inner wall of the cylinder"
and leave pores along it). They move the packing of a narrow container and the flow along a
funnel; wall adhesion sets the wall side of the SJKR cohesion property (fragment cohesion.lmp.j2,
shared with particle cohesion), wall rolling resistance the wall side of the rolling friction
(fragment rolling_resistance.lmp.j2). Without a wall friction of its own a wall has the
particles' friction; without a rolling resistance of its own a wall has none (a rolling term
switched on by the particles' effect meets 0 there). A funnel plate of its own
([dem.repose] plate_*) keeps its values under all three."""

from .base import Effect, Parameter
from .particle_friction import FromBaseFriction
from .rolling_resistance import RollingResistance


class WallFriction(FromBaseFriction):
    """Without a value of its own a wall has the base friction, as the particles do."""

    def pair_values(self, values):
        return {"coefficientFriction": (None, values["coefficient"])}


class WallRollingResistance(RollingResistance):
    """The same torque model (its contact term) on the walls' side of the property."""

    def pair_values(self, values):
        return {"coefficientRollingFriction": (None, values["coefficient"])}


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
    surfaces=("walls",),
)

WALL_ROLLING_RESISTANCE = WallRollingResistance(
    name="wall_rolling_resistance",
    description="resistance to rolling along the container and funnel walls (constant directional torque model)",
    moves=("repose_deg", "bulk_pf", "tap_pf"),
    parameters=(Parameter("coefficient", "1", 0.0, 1.0, 0.3, "particle-wall coefficient of rolling friction"),),
    fragment="rolling_resistance",
    case_keys={"wall_rolling_friction": "coefficient"},
    surfaces=("walls",),
)

WALL_ADHESION = WallAdhesion(
    name="wall_adhesion",
    description="adhesion of particles to the walls (SJKR on particle-wall contacts)",
    moves=("bulk_pf", "tap_pf"),
    parameters=(Parameter("cohesion_energy_density", "J/m3", 0.0, 1e6, 5e4,
                          "SJKR cohesion energy density between particles and walls"),),
    fragment="cohesion",
    case_keys={"wall_cohesion_energy_density": "cohesion_energy_density"},
    surfaces=("walls",),
)
