"""Model specs on the command line: ``NAME`` or ``NAME:key=value,key=value``; ``table:TABLE``.

    desmond                      Desmond eq. (1), delta and S from the case's PSDs
    desmond:moments=table        ... from the case's tabulated moments (the paper's Table 3)
    desmond:constants=dw2014     ... with another constant set of the case
    lpm                          Yu-Standish linear packing model, anchored to the pure powders
    cpm:K=9                      de Larrard's compressible packing model, compaction index 9
    table:edem                   the case's tabulated model "edem"
    dem                          the case's DEM sweep (packcli sweep), resolution=, pf=bulk|core
    rcp                          Farr-Groot random close packing of the PSDs; cut=10/90, min_um=5,
                                 classes=quick|default|fine|K (the DEM's class set), rods=N

Any model takes ``wall_mm=D``: the Benyahia-O'Neill container wall correction for a cylinder of
diameter D mm. Option values are checked against each option's type before use.
"""

from __future__ import annotations

import re

from ..errors import InputError
from .cpm import CPMModel
from .dem import DemResults
from .desmond import DesmondModel
from .lpm import LPMModel
from .rcp import RCPModel
from .tabulated import TableModel
from .wall import WallCorrected

# option types written as a/b(/c): how many numbers, and how the error message names them
_TUPLES = {"pair": (2, "two numbers low/high"), "triple": (3, "three numbers a/b/c")}
_KEY = re.compile(r"^[A-Za-z_]+$")
_VALUE = re.compile(r"^[A-Za-z0-9_./+-]+$")

MODELS = {"desmond": DesmondModel, "lpm": LPMModel, "cpm": CPMModel, "dem": DemResults, "rcp": RCPModel}


def model_names() -> list[str]:
    return sorted(MODELS) + ["table:NAME"]


def _convert(spec, name, key, value, kind):
    fld = "--model"
    if kind is None:
        return value
    if isinstance(kind, tuple):
        if value not in kind:
            raise InputError(f"{name}: {key} must be one of {', '.join(kind)} (got {value!r})", field=fld)
        return value
    typ, *rest = kind.split(":")
    try:
        if typ in _TUPLES:
            parts = tuple(float(x) for x in value.split("/"))
            if len(parts) != _TUPLES[typ][0]:
                raise ValueError
        x = int(value) if typ == "int" else float(value) if typ not in _TUPLES else None
    except ValueError:
        what = _TUPLES[typ][1] if typ in _TUPLES else f"a{'n integer' if typ == 'int' else ' number'}"
        raise InputError(f"{name}: {key} must be {what} (got {value!r})", field=fld) from None
    lo, hi = float(rest[0]), float(rest[1])
    # a NaN fails every comparison, so "not lo <= x <= hi" refuses it too
    for v in parts if typ in _TUPLES else (x,):
        if not lo <= v <= hi:
            raise InputError(f"{name}: {key} must be between {lo:g} and {hi:g} (got {value})", field=fld)
    if typ == "pair" and parts[0] >= parts[1]:
        raise InputError(f"{name}: {key} needs low < high (got {value})", field=fld)
    return parts if typ in _TUPLES else x


def parse_model(spec: str):
    """Turn a spec string into a model object, or raise InputError naming the option."""
    fld = "--model"
    name, _, opts = spec.partition(":")
    items = [i for i in opts.split(",") if i] if opts else []
    wall = None
    if name == "table":
        tname, _, rest = opts.partition(",")
        if not re.match(r"^[A-Za-z][A-Za-z0-9_]*$", tname):
            raise InputError(f"bad table name in {spec!r}", field=fld)
        items = [i for i in rest.split(",") if i]
    elif name not in MODELS:
        raise InputError(f"unknown model {name!r} (known: {', '.join(model_names())})", field=fld)
    cls = MODELS.get(name)
    kwargs = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not _KEY.match(key) or not _VALUE.match(value):
            raise InputError(f"bad option {item!r} in {spec!r} (expected key=value)", field=fld)
        if key == "wall_mm":
            wall = _convert(spec, name, key, value, "float:0.001:100000")
            continue
        options = cls.OPTIONS if cls else {}
        if key not in options:
            known = ", ".join(list(options) + ["wall_mm"])
            raise InputError(f"model {name} has no option {key!r} (options: {known})", field=fld)
        kwargs[key] = _convert(spec, name, key, value, options[key])
    model = TableModel(tname) if name == "table" else cls(**kwargs)
    return WallCorrected(model, wall) if wall is not None else model
