"""The ``[dem]`` table of a case: contact physics, DEM scaling and the experiment protocols,
validated with physical ranges. Only these numbers (and allow-listed identifiers) ever reach a
LIGGGHTS deck.

Defaults and where they come from:
* youngs_modulus_pa = 5e6: a *reduced* modulus, the usual DEM practice for packing and flow
  (packing fractions and repose angles are insensitive to E once overlaps stay below ~1 % of the
  radius; the real Fe-based metallic glass has E ~ 150 GPa). The runner prints the overlap ratio.
* restitution 0.5, friction 0.5: typical of metal powders in DEM calibration studies; the point
  of packcli is to test and calibrate them, not to trust them.
* the tap ([dem.tap], dem/experiments/tap.py): the lab taps until the volume stops changing
  (ASTM B527 / ISO 3953: 3 mm strokes, thousands of taps). The DEM taps until its compaction curve
  levels off (``plateau_change`` relative change per tap, judged on the means of windows of
  ``plateau_window`` taps) or ``taps`` (the cap) and reports the plateau of the fitted curve. The
  stroke is a length of the apparatus like every other, simulated at the same ratio to the
  particles whatever ``size_scale`` is (Froude similarity: v^2 / (g d) = 2 h / d is kept):
  ``stroke_fine_diameters`` in the case's finest D50 (the default, 0.5), ``stroke_diameters`` in
  its apparatus length (its largest D50), or ``tap_height_mm`` as a real stroke (x size_scale in
  the deck). Not the lab's 3 mm (= 40 L diameters, 160 S diameters): measured on the test case
  (0.4 / 0.75 mm spheres, 60 taps, docs/results/tap-strength.csv) strokes of 4 and 40 apparatus
  lengths fluidise the few-diameter-deep, reduced-modulus DEM bed at every tap, its plateau stays
  near the poured packing and a 1:1 mixture un-mixes (coarse fraction top - bottom third 0.7-0.8);
  0.13-0.4 compact it to a denser plateau than either powder alone. It is counted in the *finest*
  diameter because the fines are what a stroke shakes loose: in the paper case (size ratio 3.9)
  0.4 L diameters (1.6 S) un-mixed 5:3 ... 2:6 (0.43-0.54) while 0.13 L (0.5 S) compacted 5:3 to
  66.0 % at segregation 0.19 (docs/results/paper-stroke.csv).
* size_scale = 10: particles and geometry are simulated 10x larger than the real powder. Two
  reasons, both measured here: LIGGGHTS 3.8 refuses an insertion region smaller than 1e-10 m3
  (an absolute floor in Region::volume_mc, "Unable to calculate region volume"), which a bed of
  real 19-75 um particles is; and settling takes ~sqrt(H/g)/dt ~ d^-1/2 steps, so larger
  particles settle in fewer steps. Without cohesion the packing of hard frictional spheres under
  gravity is scale-free; an adhesive effect must scale itself (EEPA keeps the Bond number of the
  real powder; SJKR cohesion is given as the deck's energy density).
* apparatus = "case": every experiment's lengths (container, bed, funnel, plate) count in the
  largest D50 of the whole case (whatever size classes a run resolves), so all mixtures meet one apparatus, as in the laboratory.
  "mixture" counts each mixture in its own largest D50: cheaper for a fine powder alone, but
  its bed is then narrower relative to the coarse mixtures' (a bias along the mixture axis; every
  run states which). The small DEM test case uses it to keep the suite within its time.
* psd_quantiles = [0.1, 0.9]: each powder's PSD is truncated to its D10-D90 before it is split
  into size classes (stated with every run).
* class_rule = "volume": how a powder's cut PSD becomes its size classes (particles/classes.py):
  equal-volume classes at their volume medians, or "log" (equal ln-D bins keeping each bin's count
  and volume: the fine tail gets classes of its own). Every run prints what its classes cost in
  random close packing against the whole PSD.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..errors import InputError
from ..particles.classes import RULES as CLASS_RULES
from . import validate as v


STROKE_DIAMETERS = (0.01, 500.0)  # the range a stroke in diameters may take ([dem.tap])


@dataclass(frozen=True)
class Resolution:
    name: str
    classes_per_powder: int
    container_diameters: float  # container width / the case's apparatus length (its largest D50)
    bed_height_diameters: float  # target bed height / the apparatus length
    taps: int
    replicates: int


# From the convergence benchmark (benchmarks/convergence.py, docs/results/convergence.csv; paper
# case, fills in the side-periodic cell): the bulk PF is flat in the cell's width from 6 apparatus
# lengths (within 0.3 point from 4 for 8:0 and 5:3; the L-only bed, 69 spheres at width 4, is a
# point low there); in size classes it rises by ~0.85 x what the classes save in RCP, with a
# knee at 2 classes (+3 points for 2x the cost; 3 and 5 classes add 0.7 and 0.4 more for 1.4x
# and 2.3x). No affordable class set is converged: every bed run says how far it is.
# quick: a smoke run; default: converged in width, 2 classes; fine: 5 classes.
# taps: the cap; a run stops once its compaction curve has levelled off (30-60 taps on the test
# case's beds, docs/dem.md "The tap")
RESOLUTIONS = {
    "quick": Resolution("quick", 1, 4.0, 4.0, 60, 1),
    "default": Resolution("default", 2, 6.0, 5.0, 100, 2),
    "fine": Resolution("fine", 5, 6.0, 6.0, 200, 3),
}


@dataclass(frozen=True)
class Contact:
    """The base contact physics every model has (SI): Hertz normal, history tangential. Walls have
    the particles' values; everything else (cohesion, rolling resistance, wall friction, ...) is
    an effect, which a case may give a base value through [dem.contact] (Effect.case_keys)."""

    youngs_modulus_pa: float = 5e6
    poisson_ratio: float = 0.3
    restitution: float = 0.5
    friction: float = 0.5
    # which LIGGGHTS model a term takes where an effect switches it on (None: the effect's own;
    # dem/contact.py MODEL_CHOICES): another model form of the same physics, e.g. for twins the
    # candidates did not make (issue #14)
    rolling_model: str | None = None
    cohesion_model: str | None = None

    RANGES = {"youngs_modulus_pa": (1e4, 1e12), "poisson_ratio": (0.0, 0.49), "restitution": (0.05, 0.99),
              "friction": (0.0, 2.0)}
    # [dem.contact] key -> (the contact line's term, the models a case may choose for it): measured
    # to run and settle with LIGGGHTS 3.8 here (shared/liggghts-notes.md: off the fast path, 9-23 %
    # dearer); epsd and epsd3 need properties packcli does not set
    MODEL_CHOICES = {"rolling_model": ("rolling", ("cdt", "epsd2")), "cohesion_model": ("attraction", ("sjkr", "sjkr2"))}

    def chosen_models(self) -> dict:
        """term -> the model the case chose for it."""
        return {term: getattr(self, key) for key, (term, _) in self.MODEL_CHOICES.items() if getattr(self, key)}


def contact_keys() -> dict:
    """[dem.contact] key -> (effect, parameter) for every key an effect owns."""
    from ..effects import EFFECTS

    return {key: (eff, pname) for eff in EFFECTS.values() for key, pname in eff.case_keys.items()}


def with_contact(settings: "DemSettings", table: dict, *, file, field: str) -> "DemSettings":
    """``settings`` with a [dem.contact] (or a model's [contact]) table applied: base physics keys
    replace the contact's, effect keys set that effect's values; unknown keys are errors."""
    owned = contact_keys()
    v.check_keys(table, set(Contact.RANGES) | set(Contact.MODEL_CHOICES) | set(owned), file=file, field=field)
    base = {k: v.get_number(table, k, file=file, field=field, lo=lo, hi=hi)
            for k, (lo, hi) in Contact.RANGES.items() if k in table}
    for key, (_, allowed) in Contact.MODEL_CHOICES.items():
        if key in table:
            name = v.get_str(table, key, file=file, field=field)
            if name not in allowed:
                raise InputError(f"must be one of {', '.join(allowed)} (got {name!r})", file=file,
                                 field=f"{field}.{key}" if field else key)
            base[key] = name
    settings = replace(settings, contact=replace(settings.contact, **base))
    per_effect: dict = {}
    for key, (eff, pname) in owned.items():
        if key in table:
            p = eff.parameter(pname)
            per_effect.setdefault(eff.name, (eff, {}))[1][pname] = v.get_number(table, key, file=file, field=field,
                                                                                lo=p.lo, hi=p.hi)
    for eff, values in per_effect.values():
        settings = eff.apply(settings, eff.validate(values, file=file, field=field))
    return settings


@dataclass(frozen=True)
class DemSettings:
    contact: Contact = field(default_factory=Contact)
    size_scale: float = 10.0  # simulated diameter / real diameter
    psd_quantiles: tuple[float, float] = (0.1, 0.9)
    timestep_fraction: float = 0.2  # of the Rayleigh time of the smallest particle
    hertz_fraction: float = 0.1  # dt must stay below this fraction of the Hertz time
    settle_ke_ratio: float = 1e-5  # translational KE / (bed mass x g x mass-weighted mean diameter)
    max_settle_time_s: float = 0.5  # cap on simulated time for one settling stage
    tap_stroke_fine_diameters: float = 0.5  # the tap's stroke in the finest D50 (see above)
    tap_stroke_diameters: float | None = None  # or in apparatus lengths (the largest D50)
    tap_height_mm: float | None = None  # or as a real stroke (mm, x size_scale in the deck)
    taps: int | None = None  # the most taps a run makes; None = the resolution's
    plateau_window: int = 10  # taps per window of the plateau rule
    plateau_change: float = 2e-4  # levelled: the windows' mean height changes less than this per tap
    container_diameters: float | None = None
    bed_height_diameters: float | None = None
    max_particles: int = 60000
    # particles are created at this solid fraction in the insertion region, then poured (a deck
    # with clumps of spheres inserts them looser: dem/setup.py CLUMP_INSERT_VOLUME_FRACTION)
    insert_volume_fraction: float = 0.35
    # effect name -> validated parameter values: the case's base values ([dem.contact]) and what a
    # model file adds (later values replace earlier ones of the same effect)
    effects: dict = field(default_factory=dict)
    # the worst case a run may cost (particles x the time caps of its stages): 1e12 is ~2.6 days on
    # one core; the paper case's dearest run (fine, tap of 4:4) plans 2e11, and the settle gate
    # usually ends a run far below its cap
    max_particle_steps: float = 1e12
    repose: dict = field(default_factory=dict)
    classes_per_powder: int | None = None  # None = the resolution's (the psd_width effect sets it)
    coarsest_powder_classes: int | None = None  # the coarsest powder's own count; None = classes_per_powder
    container: str = "cylinder"  # "cylinder" (walls) or "periodic" (side-periodic box: a bed without side walls)
    apparatus: str = "case"  # lengths in the case's largest D50 ("case") or the mixture's own ("mixture")
    class_rule: str = "volume"  # particles/classes.py RULES

    def effect_values(self) -> dict:
        """Every effect this model has, in registry order (the order decks render them in)."""
        from ..effects import EFFECTS

        return {name: self.effects[name] for name in EFFECTS if name in self.effects}

    def effects_on(self) -> list:
        """(effect, values) of every effect that changes a deck, in registry order."""
        from ..effects import EFFECTS

        return [(EFFECTS[n], vals) for n, vals in self.effect_values().items() if EFFECTS[n].is_on(vals)]

    def resolved(self, resolution: Resolution) -> "DemSettings":
        return replace(
            self,
            taps=self.taps if self.taps is not None else resolution.taps,
            container_diameters=self.container_diameters or resolution.container_diameters,
            bed_height_diameters=self.bed_height_diameters or resolution.bed_height_diameters,
        )


TOP = {"contact", "size_scale", "psd_quantiles", "timestep_fraction", "hertz_fraction", "settle_ke_ratio",
       "max_settle_time_s", "tap", "fill", "max_particles", "max_particle_steps", "repose", "apparatus", "class_rule"}

APPARATUS = ("case", "mixture")
MAX_TAPS = 10000

REPOSE_KEYS = {"orifice_diameters": (3.0, 50.0), "plate_diameters": (8.0, 200.0),
               "tip_height_diameters": (2.0, 200.0), "funnel_height_diameters": (3.0, 200.0),
               "plate_friction": (0.0, 2.0), "plate_rolling_friction": (0.0, 1.0), "settle_ke_ratio": (1e-12, 1.0)}


def parse_dem(tab: dict, *, file) -> DemSettings:
    f = str(file)
    if not isinstance(tab, dict):
        raise InputError("must be a table", file=f, field="dem")
    v.check_keys(tab, TOP, file=f, field="dem")
    c = v.get_table(tab, "contact", file=f, field="dem", default={})
    s = with_contact(DemSettings(), c, file=f, field="dem.contact")
    num = {
        "size_scale": (1e-3, 1e4), "timestep_fraction": (0.01, 0.5), "hertz_fraction": (0.01, 0.5),
        "settle_ke_ratio": (1e-12, 1.0), "max_settle_time_s": (1e-4, 100.0), "max_particle_steps": (1e6, 1e15),
    }
    upd = {k: v.get_number(tab, k, file=f, field="dem", lo=lo, hi=hi) for k, (lo, hi) in num.items() if k in tab}
    if "class_rule" in tab:
        upd["class_rule"] = v.get_choice(tab, "class_rule", CLASS_RULES, file=f, field="dem")
    if "apparatus" in tab:
        upd["apparatus"] = v.get_choice(tab, "apparatus", APPARATUS, file=f, field="dem")
    if "max_particles" in tab:
        upd["max_particles"] = v.get_int(tab, "max_particles", file=f, field="dem", lo=10, hi=5e6)
    if "psd_quantiles" in tab:
        q = tab["psd_quantiles"]
        if not isinstance(q, list) or len(q) != 2:
            raise InputError("must be [low, high]", file=f, field="dem.psd_quantiles")
        lo, hi = (v.as_number(x, file=f, field="dem.psd_quantiles") for x in q)
        if not 0 < lo < hi < 1:
            raise InputError("needs 0 < low < high < 1", file=f, field="dem.psd_quantiles")
        upd["psd_quantiles"] = (lo, hi)
    tap = v.get_table(tab, "tap", file=f, field="dem", default={})
    v.check_keys(tap, {"tap_height_mm", "stroke_diameters", "stroke_fine_diameters", "taps", "plateau_window",
                       "plateau_change"}, file=f, field="dem.tap")
    if sum(k in tap for k in ("tap_height_mm", "stroke_diameters", "stroke_fine_diameters")) > 1:
        raise InputError("give the stroke once: stroke_fine_diameters (in the finest D50), stroke_diameters (in "
                         "apparatus lengths) or tap_height_mm (a real stroke)", file=f, field="dem.tap")
    if "tap_height_mm" in tap:
        upd["tap_height_mm"] = v.get_number(tap, "tap_height_mm", file=f, field="dem.tap", lo=0.001, hi=100.0)
    if "stroke_diameters" in tap:
        upd["tap_stroke_diameters"] = v.get_number(tap, "stroke_diameters", file=f, field="dem.tap",
                                                   lo=STROKE_DIAMETERS[0], hi=STROKE_DIAMETERS[1])
    if "stroke_fine_diameters" in tap:
        upd["tap_stroke_fine_diameters"] = v.get_number(tap, "stroke_fine_diameters", file=f, field="dem.tap",
                                                        lo=STROKE_DIAMETERS[0], hi=STROKE_DIAMETERS[1])
    if "taps" in tap:
        upd["taps"] = v.get_int(tap, "taps", file=f, field="dem.tap", lo=1, hi=MAX_TAPS)
    if "plateau_window" in tap:
        upd["plateau_window"] = v.get_int(tap, "plateau_window", file=f, field="dem.tap", lo=2, hi=1000)
    if "plateau_change" in tap:
        upd["plateau_change"] = v.get_number(tap, "plateau_change", file=f, field="dem.tap", lo=1e-7, hi=0.1)
    fill = v.get_table(tab, "fill", file=f, field="dem", default={})
    v.check_keys(fill, {"container_diameters", "bed_height_diameters", "container"}, file=f, field="dem.fill")
    if "container" in fill:
        upd["container"] = v.get_choice(fill, "container", ("cylinder", "periodic"), file=f, field="dem.fill")
    for k in ("container_diameters", "bed_height_diameters"):
        if k in fill:
            upd[k] = v.get_number(fill, k, file=f, field="dem.fill", lo=2.0, hi=200.0)
    rep = v.get_table(tab, "repose", file=f, field="dem", default={})
    v.check_keys(rep, set(REPOSE_KEYS), file=f, field="dem.repose")
    upd["repose"] = {k: v.get_number(rep, k, file=f, field="dem.repose", lo=lo, hi=hi)
                     for k, (lo, hi) in REPOSE_KEYS.items() if k in rep}
    return replace(s, **upd)
