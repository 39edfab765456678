"""Physical effects a DEM model can switch on: one module per effect, each with its parameters
(unit, physical range, probe strength), the observables it should move, what it means, and the
template fragment it adds to a deck (templates/fragments/<name>.lmp.j2, where it has one).

Groundwork for the validation loop (diagnose / calibrate): an effect turns a validated set of
parameter values into changed DEM settings; nothing else in packcli needs to know about it.
"""

from __future__ import annotations

from .adhesion_eepa import ADHESION_EEPA
from .base import Effect, Parameter, apply_effects
from .cohesion import COHESION
from .psd_width import PSD_WIDTH
from .rolling_resistance import ROLLING_RESISTANCE
from .wall import WALL_ADHESION, WALL_FRICTION

EFFECTS: dict[str, Effect] = {e.name: e for e in (COHESION, ADHESION_EEPA, ROLLING_RESISTANCE, WALL_FRICTION,
                                                 WALL_ADHESION, PSD_WIDTH)}

__all__ = ["EFFECTS", "Effect", "Parameter", "apply_effects"]
