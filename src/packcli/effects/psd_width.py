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
    # and particles is in benchmarks/class_sets.py. Within a D10-D90 cut the response saturates
    # (the paper's S powder: RCP 64.4 % at 1 class, 68.2 % at 3, 69.1 % at 7, 69.2 % at 12; the
    # whole PSD 73.3 %): the rest is in the tails, which [dem] psd_quantiles sets
    parameters=(Parameter("classes_per_powder", "1", 1, 12, 3, "size classes per powder", integer=True, off=1),),
)
