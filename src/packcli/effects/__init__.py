"""Physical effects a DEM model can switch on: one module per effect (effects/base.py says what
an effect declares and which hooks it may override), and this registry. Nothing outside this
package and the effect's own template fragment names an effect.
"""

from __future__ import annotations

from ..errors import InputError
from .adhesion_eepa import ADHESION_EEPA
from .base import Effect, Pair, Parameter
from .coarse_rods import COARSE_RODS
from .cohesion import COHESION
from .fine_rods import FINE_RODS
from .particle_friction import PARTICLE_FRICTION
from .psd_tails import PSD_TAILS
from .psd_width import PSD_WIDTH
from .rolling_resistance import ROLLING_RESISTANCE
from .shape import SHAPE
from .wall import WALL_ADHESION, WALL_FRICTION, WALL_ROLLING_RESISTANCE

EFFECTS: dict[str, Effect] = {e.name: e for e in (COHESION, ADHESION_EEPA, ROLLING_RESISTANCE, WALL_FRICTION,
                                                 WALL_ROLLING_RESISTANCE, WALL_ADHESION, PSD_WIDTH, PSD_TAILS,
                                                 SHAPE, COARSE_RODS, FINE_RODS, PARTICLE_FRICTION)}



def effect(name: str, *, field: str, file=None) -> Effect:
    """The registered effect ``name``, or an InputError naming the field and the known effects."""
    if name not in EFFECTS:
        raise InputError(f"unknown effect {name!r} (known: {', '.join(EFFECTS)})", file=file, field=field)
    return EFFECTS[name]


__all__ = ["EFFECTS", "Effect", "Pair", "Parameter", "effect"]
