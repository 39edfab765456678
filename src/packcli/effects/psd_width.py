"""Each powder as several size classes instead of one size: the width of the PSD (the paper's S
powder spans 8.6-43.7 um between D10 and D90). Fines fill the voids of the coarse, so width
raises the packing fraction; the number of classes is the parameter (it costs particles)."""

from .base import Effect, Parameter

PSD_WIDTH = Effect(
    name="psd_width",
    description="powders resolved into size classes between D10 and D90 instead of one diameter",
    moves=("bulk_pf", "tap_pf"),
    parameters=(Parameter("classes_per_powder", "1", 1, 4, 3, "size classes per powder", integer=True),),
    fragment=None,
    contact_fields={},
    settings_fields={"classes_per_powder": "classes_per_powder"},
)
