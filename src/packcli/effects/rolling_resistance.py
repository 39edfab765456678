"""Rolling resistance: a torque opposing relative rotation (LIGGGHTS ``rolling_friction cdt``, on
the hertz/history fast path; ``epsd2`` would add viscous damping but is 23 % slower here). It
stands for non-spherical shape and surface asperities (the paper's rods and satellites, Fig. 1):
it raises the angle of repose strongly and loosens a poured bed. Particle-particle and
particle-wall. Fragment: templates/fragments/rolling_resistance.lmp.j2."""

from .base import Effect, Parameter

ROLLING_RESISTANCE = Effect(
    name="rolling_resistance",
    description="resistance to rolling (shape, asperities), constant directional torque model",
    moves=("repose_deg", "bulk_pf", "tap_pf"),
    parameters=(Parameter("coefficient", "1", 0.0, 1.0, 0.3, "coefficient of rolling friction"),),
    fragment="rolling_resistance",
    contact_fields={"coefficient": ("rolling_friction", "wall_rolling_friction")},
)
