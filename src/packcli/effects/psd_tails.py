"""The tails of each powder's PSD beyond the D10-D90 cut that the size classes are drawn from: the
mass fraction ``tail_mass`` is left out at each end (the cut [q, 1 - q]; 0.1 = the D10-D90 of
psd_width's classes, where this effect is off). The fines of the lower tail fill the voids between
the coarse of the upper one, so a wider cut raises the packing fraction towards the whole PSD's.
It changes only the cut: with one class per powder (no psd_width) a powder is its D50 whatever
the cut, and the deck is unchanged. Adds no deck lines: other particle templates."""

from .base import Effect, Parameter


class PsdTails(Effect):
    def settings_update(self, values):
        q = float(values["tail_mass"])
        return {"psd_quantiles": (q, 1.0 - q)}


PSD_TAILS = PsdTails(
    name="psd_tails",
    description="each powder's size classes drawn from a wider cut of its PSD than D10-D90",
    moves=("bulk_pf", "tap_pf"),
    # The paper's S powder in 3 equal-volume classes (Farr-Groot RCP, benchmarks/class_sets.py):
    # 68.3 % within D10-D90, 69.2 % within D5-D95, 69.9 % within D2-D98; in 5 classes 68.9, 70.2,
    # 71.1 %; the whole PSD 73.3 %. The fine tail costs time steps (the smallest class sets dt):
    # D5-D95 in 3 classes is 1.26x the particle-steps of D10-D90, D2-D98 1.48x.
    parameters=(Parameter("tail_mass", "1", 0.001, 0.1, 0.05, "PSD mass fraction left out at each end of the cut",
                          off=0.1),),
)
