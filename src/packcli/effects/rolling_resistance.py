"""Rolling resistance: a torque opposing relative rotation (LIGGGHTS ``rolling_friction cdt``, on
the hertz/history fast path; ``epsd2`` would add viscous damping but is 23 % slower here, and is
what another effect may ask for: EEPA). It stands for non-spherical shape and surface asperities
(the paper's rods and satellites, Fig. 1): it raises the angle of repose strongly and loosens a
poured bed. Particle-particle contacts only: the walls' rolling resistance is ``wall_rolling_resistance``
(effects/wall.py) and a funnel plate of its own keeps its own (issue #14: a probe that also set the
walls and plate lowered a rough plate's 0.9 to 0.3 and the coarse heap *fell* under "more rolling
resistance"). Fragment: templates/fragments/rolling_resistance.lmp.j2 (shared with the walls')."""

from .base import Effect, Parameter


class RollingResistance(Effect):
    def contact_terms(self, values):
        return {"rolling": "cdt"}

    def pair_values(self, values):
        c = values["coefficient"]
        return {"coefficientRollingFriction": (c, None)}


ROLLING_RESISTANCE = RollingResistance(
    name="rolling_resistance",
    description="resistance to rolling between particles (shape, asperities), constant directional torque model",
    moves=("repose_deg", "bulk_pf", "tap_pf", "flow_coefficient"),
    parameters=(Parameter("coefficient", "1", 0.0, 1.0, 0.3, "coefficient of rolling friction"),),
    fragment="rolling_resistance",
    case_keys={"rolling_friction": "coefficient"},
)
