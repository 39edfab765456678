"""Each powder as several size classes instead of one size: the width of the PSD (the paper's S
powder spans 8.6-43.7 um between D10 and D90). Fines fill the voids of the coarse, so width
raises the packing fraction; the number of classes is the parameter (it costs particles). It
adds no deck lines of its own: more particle templates, which the deck renders for any classes."""

from .base import Effect, Parameter


class PsdWidth(Effect):
    def settings_update(self, values):
        return {"classes_per_powder": int(values["classes_per_powder"])}


PSD_WIDTH = PsdWidth(
    name="psd_width",
    description="powders resolved into size classes between D10 and D90 instead of one diameter",
    moves=("bulk_pf", "tap_pf"),
    # up to 12: the paper case's diagnosis asked for 7.3 (README); what a class count costs in RCP
    # and particles is in benchmarks/class_sets.py
    parameters=(Parameter("classes_per_powder", "1", 1, 12, 3, "size classes per powder", integer=True, off=1),),
)
