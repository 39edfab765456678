"""Sliding friction between particles other than the case's base value ([dem.contact] friction,
ASSUMED 0.5 for the paper case, case/dem_table.py). Friction sets how far a frictional bed stays
from random close packing: the jamming fraction of spheres falls from about 0.64 at zero friction
to about 0.55 at high friction (Silbert, Soft Matter 6, 2918 (2010); Song, Wang & Makse, Nature
453, 629 (2008)), and the angle of repose rises with it (Zhou et al., PRE 64, 021301 (2001)). The
README's loop on the paper case asked for it: every tapped S bed sits 2-3.5 points under its size
classes' random close packing, frictionless beds within 1 (measured since: 0.2 raises the paper's S
bed by 1.0 point of the 10 Table 2 asks, README step 2b). Particle-particle contacts only: the
walls keep the base value (``wall_friction`` is theirs) and a funnel plate of its own keeps its
own. No fragment: a per-pair property of the contact line."""

from .base import Effect, Parameter


class FromBaseFriction(Effect):
    """A friction coefficient that replaces the base value on its side (this effect's particles,
    wall_friction's walls): off is the base value, and a coefficient of 0 is frictionless, not no
    effect."""

    def is_on(self, values):
        return True

    def current_value(self, settings, parameter):
        values = settings.effect_values().get(self.name)
        return float(values[parameter]) if values else settings.contact.friction


class ParticleFriction(FromBaseFriction):
    def pair_values(self, values):
        return {"coefficientFriction": (values["coefficient"], None)}


PARTICLE_FRICTION = ParticleFriction(
    name="particle_friction",
    description="sliding friction between particles other than the case's base friction (surface finish)",
    moves=("bulk_pf", "tap_pf", "repose_deg"),
    # probe 0.2: smoother than the ASSUMED 0.5, toward the frictionless beds that reach random
    # close packing; the range is the base value's ([dem.contact] friction)
    parameters=(Parameter("coefficient", "1", 0.0, 2.0, 0.2, "particle-particle sliding friction coefficient"),),
    surfaces=("particles",),
)
