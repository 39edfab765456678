"""Adhesion through the Edinburgh elasto-plastic adhesion model (EEPA; Thakur, Morrissey, Sun,
Chen & Ooi, Granular Matter 16 (2014) 383), the contact model the paper used in EDEM (section 2.3:
"constant pull-off force, contact plasticity ratio"). LIGGGHTS 3.8: ``model edinburgh``.

A contact loads along Hertz (F = k1 d^1.5), unloads along a stiffer branch k2 = k1 / (1 - lambda_p)
(plastic overlap remains), and pulls apart with an adhesive branch whose depth is set by the
surface energy (JKR pull-off 1.5 pi gamma a, capped by the plastic history): adhesion grows with
how hard a contact was pressed. Fines are the more adhesive (pull-off ~ R against weight ~ R^3).
It loosens a poured bed, raises the Hausner ratio and the angle of repose. Fragment:
templates/fragments/adhesion_eepa.lmp.j2.

How packcli sets it up (each point measured with LIGGGHTS 3.8 here, tests/test_eepa.py):
* one free parameter, the surface energy of the *real* powder; the deck gets gamma * size_scale^2,
  which keeps the granular Bond number (pull-off / weight ~ gamma / R^2) of the real powder;
* the plasticity ratio is not free: it is chosen so that a non-adhesive impact has the case's
  coefficient of restitution (``plastic_restitution`` below is the closed form; a two-body
  LIGGGHTS collision reproduces it within 0.2 %), so switching EEPA on keeps the collisions'
  restitution. It does not keep the beds and heaps: EEPA at zero adhesion is not the Hertz
  baseline (``reference`` below; on the paper case's L bed of rods, 8 seeds, README step 3i: the
  poured PF 1.8 points lower with epsd2 rolling at the case's 0.1 and the same as Hertz's with
  none, the tapped PF 2.4-3.6 points lower either way: plastic contacts take up the taps);
* the model's viscous damping uses k1 in N/m^1.5 as if it were N/m (``normal_model_edinburgh.h``):
  one damping constant for every overlap, so the coefficientRestitution written is not the
  viscous part's rebound. At 0.5 every run blew up; at 0.95 (packcli until session 30) a
  one-sphere impact without plasticity rebounded with 0.24-0.60 (deck spheres 0.19-1.5 mm,
  0.04-1 m/s) and 0.17-0.36 with it, not the case's 0.5, and the over-damped beds compacted less
  under the taps than Hertz's (README step 3j). At 0.999 impacts rebound as the case's (0.49-0.50)
  but a resting contact is damped ten times less than a Hertz one. (A small-funnel heap of
  adhesive S rods did not come to rest at 0.999 nor at 0.99, README 3j: at 0.99 its funnel was
  still discharging, a trickle near the arching limit.) The deck writes 0.99,
  whose damping constant is what the Hertz baseline's damping is at the overlap under one
  particle's weight (``damping_over_hertz_at_rest``: 0.92 for the paper case's S D50, 0.52 for
  L's), so a bed at rest is damped as the baseline's; its impacts rebound with 0.40-0.47 for the
  case's 0.5, 21 % less at most (benchmarks/eepa_rebound.py; tests/test_eepa.py holds both);
  the time step stays below 0.2 of the damping time;
* rolling resistance with EEPA is ``epsd2``: ``edinburgh`` + ``cdt`` never settled (kinetic energy
  stuck at ~1e-9 J in a 55-sphere bed for 0.5 s), ``edinburgh`` + ``epsd2`` settles like Hertz.
  No EEPA combination is on LIGGGHTS' fast path except ``tangential no_history``, which has no
  static friction; packcli keeps ``tangential history`` like the baseline.
"""

from __future__ import annotations

import math

from .base import Effect, Parameter

# the deck's coefficientRestitution under EEPA: damps a resting contact as the Hertz baseline's does
# (the module text); the plasticity carries the rest of the case's restitution
VISCOUS_RESTITUTION = 0.99
OVERLAP_EXPONENT = 1.5  # Hertzian loading branch (Thakur et al. 2014, n = 3/2)
ADHESION_EXPONENT = 1.5  # adhesive branch exponent (Thakur et al. 2014 use 1.5)
DAMPING_STEP_FRACTION = 0.2  # dt <= this x (m_eff / damping coefficient)

class AdhesionEEPA(Effect):
    def contact_terms(self, values):
        return {"normal": "edinburgh"}

    def term_models(self, values):
        return {"rolling": "epsd2"}  # edinburgh + cdt never settles (the module text)

    def pair_values(self, values):
        # the restitution comes mostly from the plasticity (deck_values); the viscous part damps a
        # resting contact as the Hertz baseline does (the module text)
        # (on every contact: the plate's too, one contact line)
        return {"coefficientRestitution": (VISCOUS_RESTITUTION, VISCOUS_RESTITUTION, VISCOUS_RESTITUTION)}

    def deck_values(self, values, settings):
        return deck_values(settings.contact.restitution, values["surface_energy"], settings.size_scale)

    def timestep_limit(self, values, *, radius, density, contact):
        t_d = damping_time(radius, density, contact.youngs_modulus_pa, contact.poisson_ratio, VISCOUS_RESTITUTION)
        return DAMPING_STEP_FRACTION * t_d, "EEPA damping"


ADHESION_EEPA = AdhesionEEPA(
    name="adhesion_eepa",
    description="elasto-plastic adhesion (Edinburgh EEPA, the paper's EDEM model): load-dependent pull-off",
    moves=("bulk_pf", "tap_pf", "repose_deg"),
    parameters=(Parameter("surface_energy", "J/m2", 0.0, 1.0, 1e-3,
                          "surface energy of the real powder (the deck scales it by size_scale^2)"),),
    fragment="adhesion_eepa",
    case_keys={"surface_energy": "surface_energy"},
    # EEPA at zero adhesion is not the Hertz baseline (plastic contacts, epsd2 rolling; measured on
    # the test case: bulk PF 1-2 points lower, a 1:0 heap 11 deg instead of none)
    reference={"surface_energy": 1e-9},
    # its normal model is the walls' and the plate's too (one contact line): their viscous
    # restitution follows it
    surfaces=("particles", "walls", "plate"),
)


def plastic_restitution(plasticity_ratio: float) -> float:
    """Coefficient of restitution of a non-adhesive EEPA impact without viscous damping: the
    energy given back along the unloading branch k2 (d^1.5 - dp^1.5) over the energy stored along
    k1 d^1.5, with dp^1.5 = lambda_p dmax^1.5. Independent of the impact speed."""
    lam = float(plasticity_ratio)
    if not 0.0 <= lam < 1.0:
        raise ValueError("plasticity ratio must be in [0, 1)")
    if lam == 0.0:
        return 1.0
    r = 1.0 - lam  # k1 / k2
    q = lam ** (2.0 / 3.0)  # dp / dmax
    returned = (0.4 * (1.0 - q**2.5) - lam * (1.0 - q)) / r  # in units of k1 dmax^2.5
    return math.sqrt(max(returned, 0.0) / 0.4)


def plasticity_ratio_for(restitution: float, viscous_restitution: float = VISCOUS_RESTITUTION) -> float:
    """The plasticity ratio whose plastic restitution times the viscous one is ``restitution``."""
    from scipy.optimize import brentq

    target = restitution / viscous_restitution
    if target >= 1.0:
        return 0.0
    return float(brentq(lambda lam: plastic_restitution(lam) - target, 0.0, 1.0 - 1e-12, xtol=1e-12))


def deck_surface_energy(surface_energy: float, size_scale: float) -> float:
    """Surface energy for the scaled-up particles with the real powder's Bond number."""
    return surface_energy * size_scale**2


def contact_constants(radius: float, density: float, E: float, nu: float, on_wall: bool = False):
    """(m_eff, k1) of a contact between two equal spheres of this radius, or of one sphere and a
    flat wall of the same material (``on_wall``: the wall's mass and radius infinite), as LIGGGHTS
    forms them: k1 = 4/3 Y* sqrt(R*), the Hertz and EEPA loading constant (N/m^1.5)."""
    mass = density * 4.0 / 3.0 * math.pi * radius**3
    m_eff, r_eff = (mass, radius) if on_wall else (0.5 * mass, 0.5 * radius)
    y_eff = E / (2.0 * (1.0 - nu * nu))
    return m_eff, 4.0 / 3.0 * y_eff * math.sqrt(r_eff)


def eepa_damping(written: float, m_eff: float, k1: float) -> float:
    """LIGGGHTS' edinburgh damping constant (normal_model_edinburgh.h): k1 taken as a linear
    stiffness, so one constant for every overlap."""
    return math.sqrt(4.0 * m_eff * k1 / (1.0 + (math.pi / math.log(written)) ** 2))


def hertz_damping(restitution: float, m_eff: float, k1: float, overlap: float) -> float:
    """LIGGGHTS' Hertz damping constant at this overlap (normal_model_hertz.h): 2 sqrt(5/6) beta
    sqrt(S_n m_eff), S_n = 2 Y* sqrt(R* overlap) = 1.5 k1 sqrt(overlap)."""
    beta = -math.log(restitution) / math.hypot(math.log(restitution), math.pi)
    return 2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(1.5 * k1 * math.sqrt(overlap) * m_eff)


def resting_overlap(k1: float, load: float) -> float:
    """The overlap at which the loading branch k1 d^1.5 carries ``load`` (no adhesion)."""
    return (load / k1) ** (2.0 / 3.0)


def damping_time(radius: float, density: float, E: float, nu: float, viscous_restitution: float) -> float:
    """m_eff / gamma_n of LIGGGHTS' edinburgh model for two equal spheres of this radius."""
    m_eff, k1 = contact_constants(radius, density, E, nu)
    return m_eff / eepa_damping(viscous_restitution, m_eff, k1)


def damping_over_hertz_at_rest(written: float, restitution: float, radius: float, density: float, E: float,
                               nu: float, g: float = 9.81, on_wall: bool = False) -> float:
    """EEPA's damping constant for ``written`` over the Hertz baseline's (LIGGGHTS ``model hertz``
    at the case's ``restitution``) for two equal spheres pressed together by one's weight, or
    (``on_wall``) one sphere resting on a wall."""
    m_eff, k1 = contact_constants(radius, density, E, nu, on_wall)
    weight = density * 4.0 / 3.0 * math.pi * radius**3 * g
    overlap = resting_overlap(k1, weight)
    return eepa_damping(written, m_eff, k1) / hertz_damping(restitution, m_eff, k1, overlap)


def deck_values(restitution: float, surface_energy: float, size_scale: float) -> dict:
    """What the fragment needs: the plasticity that gives the case's restitution, the deck's surface energy."""
    lam = plasticity_ratio_for(restitution)
    return {
        "restitution": restitution,
        "surface_energy": surface_energy,
        "surface_energy_deck": deck_surface_energy(surface_energy, size_scale),
        "plasticity_ratio": lam,
        "unloading_stiffness": 1.0 / (1.0 - lam),
        "viscous_restitution": VISCOUS_RESTITUTION,
        "overlap_exponent": OVERLAP_EXPONENT,
        "adhesion_exponent": ADHESION_EXPONENT,
    }
