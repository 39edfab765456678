"""DEM models of a case: ``CASE/models/<name>.toml``, the base contact physics plus the effects
switched on, with their parameter values. ``baseline`` without a file is the case's own ``[dem]``.
Sweeps of different models live in different folders (results/dem/<model>/...) and never mix;
a deck that another model already ran to the end is taken from there (dem/runner.adopt_finished).

    [model]
    description = "baseline + cohesion of the fines"
    [contact]                       # overrides of the case's [dem.contact] (optional)
    friction = 0.5
    [effects.cohesion]
    cohesion_energy_density = 2e4
    [pour]                          # how the powder is poured (optional)
    insert_volume_fraction = 0.15   # created at this solid fraction, then falls (default 0.35)

A ``[pour]`` table models another way of filling the same apparatus: a lower insertion fraction
is a taller, more dilute rain whose particles land faster. It is how the twin tests make data in a
pour no candidate has (tests/test_independent_twins.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from ..case import validate as v
from ..case.dem_table import DemSettings, with_contact
from ..case.loader import parse_toml
from ..errors import InputError
from .contact import contact_model


@dataclass
class ModelFile:
    name: str
    settings: DemSettings
    effects: dict = field(default_factory=dict)  # effect name -> validated parameter values
    description: str = ""
    file: Path | None = None
    contact: dict = field(default_factory=dict)  # the file's [contact] overrides, as validated numbers
    pour: dict = field(default_factory=dict)  # the file's [pour] overrides, as validated numbers


# [pour] keys and their ranges: insert/pack does not reach a solid fraction much above 0.35 with
# overlapcheck (random sequential addition of spheres jams near 0.38), and below 0.05 the rain is
# seven times taller than the default's for the same bed
POUR_KEYS = {"insert_volume_fraction": (0.05, 0.35)}


def check_model_name(name: str, field: str = "--model") -> str:
    if isinstance(name, str) and v.MODEL_RE.fullmatch(name.lower()) and not v.MODEL_RE.fullmatch(name):
        raise InputError(f"{name!r}: model names are lower case (a case-insensitive file system would mix "
                         f"{name} and {name.lower()})", field=field)
    return v.check_text(name, file=None, field=field, pattern=v.MODEL_RE)


def model_path(case, name: str) -> Path:
    return case.root / "models" / f"{name}.toml"


def load_model(case, name: str = "baseline") -> ModelFile:
    from ..effects import effect

    check_model_name(name)
    path = model_path(case, name)
    if not path.exists():
        if name == "baseline":
            return ModelFile("baseline", case.dem, {}, "the case's [dem] table")
        raise InputError(f"no model file (expected {path})", field="--model")
    f = str(path)
    raw = parse_toml(path)
    v.check_keys(raw, {"model", "contact", "effects", "pour"}, file=f, field="")
    meta = v.get_table(raw, "model", file=f, field="", default={})
    v.check_keys(meta, {"description"}, file=f, field="model")
    desc = v.get_str(meta, "description", file=f, field="model", default="")
    contact = v.get_table(raw, "contact", file=f, field="", default={})
    settings = with_contact(case.dem, contact, file=f, field="contact")
    pour_table = v.get_table(raw, "pour", file=f, field="", default={})
    v.check_keys(pour_table, set(POUR_KEYS), file=f, field="pour")
    pour = {k: v.get_number(pour_table, k, file=f, field="pour", lo=lo, hi=hi)
            for k, (lo, hi) in POUR_KEYS.items() if k in pour_table}
    settings = replace(settings, **pour)
    effects = {}
    for ename, values, fld in v.named_tables(v.get_table(raw, "effects", file=f, field="", default={}), "effects",
                                             file=f):
        eff = effect(ename, file=f, field=fld)
        effects[ename] = eff.validate(values, file=f, field="effects")
        settings = eff.apply(settings, effects[ename])
    try:  # effects that need different models of one term of the contact line cannot be combined
        contact_model(settings.effects_on(), settings.contact.chosen_models())
    except InputError as exc:
        raise InputError(exc.detail, file=f, field="effects") from None
    return ModelFile(name, settings, effects, desc, path,
                     {k: x if isinstance(x, str) else float(x) for k, x in contact.items()}, pour)


def model_text(description: str, effects: dict, contact: dict | None = None, comments=(),
               pour: dict | None = None) -> str:
    """A model file's TOML: the description, the [contact] and [pour] overrides and one
    [effects.NAME] table per effect. load_model reads back what this writes, to the last bit: numbers are written
    as the shortest text that round-trips (repr), so a calibrated value renders the decks its
    calibration ran, and a sweep of the file finds them cached."""
    import json

    lines = [f"# {c}" for c in comments]
    # a JSON string of printable text is a TOML basic string
    lines += ["[model]", f"description = {json.dumps(description, ensure_ascii=True)}"]
    if contact:
        lines.append("[contact]")
        lines += [f"{k} = {json.dumps(x) if isinstance(x, str) else repr(float(x))}" for k, x in contact.items()]
    if pour:
        lines.append("[pour]")
        lines += [f"{k} = {float(x)!r}" for k, x in pour.items()]
    for name, values in effects.items():
        lines.append(f"[effects.{name}]")
        lines += [f"{k} = {float(x)!r}" for k, x in values.items()]
    return "\n".join(lines) + "\n"


def write_model(case, name: str, *, description: str, effects: dict, contact: dict | None = None,
                comments=(), pour: dict | None = None) -> Path:
    """Write CASE/models/NAME.toml (atomically) and check that it loads as written."""
    from ..fileio import write_text

    check_model_name(name)
    path = write_text(model_path(case, name), model_text(description, effects, contact, comments, pour))
    load_model(case, name)
    return path
