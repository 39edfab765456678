"""Particle-wall contact different from particle-particle: wall friction and wall adhesion (the
paper, section 3: fines "easily stick to the inner wall of the cylinder" and leave pores along
it). Both move the packing of a narrow container; wall adhesion uses the cohesion fragment with
only the wall pairs non-zero."""

from .base import Effect, Parameter

WALL_FRICTION = Effect(
    name="wall_friction",
    description="sliding friction between particles and the container or funnel walls",
    moves=("bulk_pf", "tap_pf", "repose_deg"),
    parameters=(Parameter("coefficient", "1", 0.0, 2.0, 1.0, "particle-wall sliding friction coefficient"),),
    fragment=None,
    contact_fields={"coefficient": "wall_friction"},
)

WALL_ADHESION = Effect(
    name="wall_adhesion",
    description="adhesion of particles to the walls (SJKR on particle-wall contacts)",
    moves=("bulk_pf", "tap_pf"),
    parameters=(Parameter("cohesion_energy_density", "J/m3", 0.0, 1e6, 5e4,
                          "SJKR cohesion energy density between particles and walls"),),
    fragment="cohesion",
    contact_fields={"cohesion_energy_density": "wall_cohesion_energy_density"},
)
