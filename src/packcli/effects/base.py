"""What an effect declares, and how a set of effects changes the DEM settings."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..case.validate import as_number
from ..errors import InputError


@dataclass(frozen=True)
class Parameter:
    name: str
    unit: str
    lo: float  # physical range
    hi: float
    probe: float  # strength used by diagnose to measure the effect's response
    description: str
    integer: bool = False  # a count (size classes): 2.5 is refused, not truncated


@dataclass(frozen=True)
class Effect:
    name: str
    description: str  # what it means physically
    moves: tuple[str, ...]  # observables it should move
    parameters: tuple[Parameter, ...]
    fragment: str | None  # template fragment it adds (templates/fragments/<fragment>.lmp.j2)
    contact_fields: dict  # parameter name -> DemSettings.contact field(s) it sets
    settings_fields: dict = dataclasses.field(default_factory=dict)  # parameter -> DemSettings field
    # parameter values at which the effect is switched on with (almost) no strength, for an effect
    # whose switching-on changes more than its strength (EEPA: another normal and rolling model);
    # diagnose measures its response from there and reports the switch's own shift apart
    reference: dict | None = None

    def parameter(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def validate(self, values: dict, *, file=None, field: str = "") -> dict:
        where = f"{field}.{self.name}" if field else self.name
        known = {p.name for p in self.parameters}
        for k in values:
            if k not in known:
                raise InputError(f"unknown parameter {k!r} (parameters: {', '.join(sorted(known))})", file=file,
                                 field=f"{where}.{k}")
        out = {}
        for p in self.parameters:
            if p.name not in values:
                raise InputError(f"missing ({p.description}, {p.unit}, {p.lo:g}..{p.hi:g})", file=file,
                                 field=f"{where}.{p.name}")
            v = as_number(values[p.name], file=file, field=f"{where}.{p.name}")
            if not p.lo <= v <= p.hi:
                raise InputError(f"{v:g} {p.unit} is outside the physical range {p.lo:g}..{p.hi:g}", file=file,
                                 field=f"{where}.{p.name}")
            if p.integer and v != int(v):
                raise InputError(f"must be a whole number (got {v:g})", file=file, field=f"{where}.{p.name}")
            out[p.name] = float(v)
        return out

    def apply(self, settings, values: dict):
        contact = settings.contact
        upd = {}
        for pname, fields in self.contact_fields.items():
            for f in (fields if isinstance(fields, tuple) else (fields,)):
                upd[f] = values[pname]
        if upd:
            settings = dataclasses.replace(settings, contact=dataclasses.replace(contact, **upd))
        supd = {f: values[p] for p, f in self.settings_fields.items()}
        return dataclasses.replace(settings, **supd) if supd else settings


def apply_effects(settings, effects: dict[str, dict]):
    """DEM settings with every named effect switched on at its validated values."""
    from . import EFFECTS

    for name, values in effects.items():
        if name not in EFFECTS:
            raise InputError(f"unknown effect {name!r} (known: {', '.join(EFFECTS)})", field="effects")
        settings = EFFECTS[name].apply(settings, EFFECTS[name].validate(values))
    return settings
