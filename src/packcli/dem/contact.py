"""The contact model of a deck, assembled from the base physics and the effects that are on:
the ``model ... tangential ... [cohesion ...] [rolling_friction ...]`` line (pair style and every
wall) and the per-pair properties the contact fragment and the effects' fragments render.

All the line's combinations packcli makes are on LIGGGHTS 3.8's compiled fast path but EEPA's
(shared/liggghts-notes.md): hertz/history with sjkr and cdt; epsd2 rolling and sjkr2 are not,
and cost 9-23 % more for the same physics.
"""

from __future__ import annotations

from ..effects import Pair
from ..errors import InputError

# the terms of the line, in the order LIGGGHTS reads them, and the keyword of each (LIGGGHTS calls
# an attractive normal force model its "cohesion" model)
TERMS = (("normal", "model"), ("tangential", "tangential"), ("attraction", "cohesion"), ("rolling", "rolling_friction"))
BASE_TERMS = {"normal": "hertz", "tangential": "history"}
SIDES = ("particles", "walls", "plate")  # the sides of a per-pair property (effects.Pair, Effect.surfaces)


def contact_model(on, chosen: dict | None = None) -> dict:
    """term -> model for the effects that are on ((effect, values) pairs); two effects asking
    different models of one term is an error of the model that combines them. ``chosen``: term ->
    the model the case chose ([dem.contact] rolling_model, cohesion_model), for a term an effect
    switched on; against a model another effect needs it is an error too."""
    terms, set_by, asked, asked_by = dict(BASE_TERMS), {}, {}, {}
    for eff, values in on:
        for term, model in eff.contact_terms(values).items():
            if term in set_by and terms[term] != model:
                raise InputError(f"{eff.name} needs {term} {model}, {set_by[term]} needs {term} {terms[term]}: they cannot "
                                 "be combined in one model", field="effects")
            terms[term], set_by[term] = model, eff.name
        for term, model in eff.term_models(values).items():
            if term in asked and asked[term] != model:
                raise InputError(f"{eff.name} needs {term} {model}, {asked_by[term]} needs {term} {asked[term]}: they cannot "
                                 "be combined in one model", field="effects")
            asked[term], asked_by[term] = model, eff.name
    for term, model in asked.items():
        if term in terms:
            terms[term] = model
    for term, model in (chosen or {}).items():
        if term in asked and asked[term] != model:
            raise InputError(f"{asked_by[term]} needs {term} {asked[term]}, the case chose {term} {model}: they cannot "
                             "be combined in one model", field="dem.contact")
        if term in terms:
            terms[term] = model
    return terms


def contact_line(terms: dict) -> str:
    return " ".join(f"{keyword} {terms[term]}" for term, keyword in TERMS if term in terms)


def pair_properties(contact, on, plate: dict | None = None) -> dict:
    """property name -> Pair(particle-particle, particle-wall, particle-plate): restitution and
    friction from the base physics (walls as the particles), then every effect's values on the
    sides of its ``surfaces``; a property an effect brings starts at zero. ``plate``: property ->
    value of the experiment's plate surface of its own (its friction and rolling resistance), or
    None: the plate is part of the walls. A plate of its own is changed by an effect only where the
    effect names a plate value; what it does not state is the walls' base value (restitution,
    friction) or zero (a property an effect brings: wall adhesion does not reach it)."""
    base = {"coefficientRestitution": [contact.restitution, contact.restitution, None],
            "coefficientFriction": [contact.friction, contact.friction, None]}
    pairs = {name: list(sides) for name, sides in base.items()}
    for eff, values in on:
        for name, sides in eff.pair_values(values).items():
            cur = pairs.setdefault(name, [0.0, 0.0, None])
            for i, value in enumerate(sides):
                if value is not None:
                    if SIDES[i] not in eff.surfaces:  # a plug-in's mistake, not the user's input
                        raise ValueError(f"effect {eff.name} sets the {SIDES[i]} side of {name} but acts on "
                                         f"{', '.join(eff.surfaces)} (Effect.surfaces)")
                    cur[i] = value
    if plate:
        for name, cur in pairs.items():
            if cur[2] is None:
                cur[2] = plate.get(name, None if name in base else 0.0)
    return {name: Pair(*v) for name, v in pairs.items()}
