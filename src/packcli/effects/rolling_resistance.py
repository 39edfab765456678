"""Rolling resistance: a torque opposing relative rotation (LIGGGHTS ``rolling_friction cdt``, on
the hertz/history fast path; ``epsd2`` would add viscous damping but is 23 % slower here, and is
what another effect may ask for: EEPA). It stands for non-spherical shape and surface asperities
(the paper's rods and satellites, Fig. 1): it raises the angle of repose strongly and loosens a
poured bed. Particle-particle and particle-wall alike. Fragment:
templates/fragments/rolling_resistance.lmp.j2."""

from .base import Effect, Parameter


class RollingResistance(Effect):
    def contact_terms(self, values):
        return {"rolling": "cdt"}

    def pair_values(self, values):
        c = values["coefficient"]
        return {"coefficientRollingFriction": (c, c)}


ROLLING_RESISTANCE = RollingResistance(
    name="rolling_resistance",
    description="resistance to rolling (shape, asperities), constant directional torque model",
    moves=("repose_deg", "bulk_pf", "tap_pf"),
    parameters=(Parameter("coefficient", "1", 0.0, 1.0, 0.3, "coefficient of rolling friction"),),
    fragment="rolling_resistance",
    case_keys={"rolling_friction": "coefficient"},
)
