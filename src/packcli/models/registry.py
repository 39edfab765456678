"""Model specs on the command line: ``NAME`` or ``NAME:key=value,key=value``; ``table:TABLE``.

    desmond                      Desmond eq. (1), delta and S from the case's PSDs
    desmond:moments=table        ... from the case's tabulated moments (the paper's Table 3)
    desmond:constants=dw2014     ... with another constant set of the case
    table:edem                   the case's tabulated model "edem"
"""

from __future__ import annotations

import re

from ..errors import InputError
from .desmond import DesmondModel
from .tabulated import TableModel

_KEY = re.compile(r"^[a-z_]+$")
_VALUE = re.compile(r"^[A-Za-z0-9_.-]+$")

MODELS = {"desmond": DesmondModel}


def model_names() -> list[str]:
    return sorted(MODELS) + ["table:NAME"]


def parse_model(spec: str):
    """Turn a spec string into a model object, or raise InputError naming the option."""
    fld = "--model"
    if spec.startswith("table:"):
        name = spec[len("table:"):]
        if not re.match(r"^[A-Za-z][A-Za-z0-9_]*$", name):
            raise InputError(f"bad table name in {spec!r}", field=fld)
        return TableModel(name)
    name, _, opts = spec.partition(":")
    if name not in MODELS:
        raise InputError(f"unknown model {name!r} (known: {', '.join(model_names())})", field=fld)
    cls = MODELS[name]
    kwargs = {}
    if opts:
        for item in opts.split(","):
            key, eq, value = item.partition("=")
            if not eq or not _KEY.match(key) or not _VALUE.match(value):
                raise InputError(f"bad option {item!r} in {spec!r} (expected key=value)", field=fld)
            if key not in cls.OPTIONS:
                raise InputError(f"model {name} has no option {key!r} (options: {', '.join(cls.OPTIONS)})",
                                 field=fld)
            allowed = cls.OPTIONS[key]
            if allowed is not None and value not in allowed:
                raise InputError(f"{name}: {key} must be one of {', '.join(allowed)} (got {value!r})", field=fld)
            kwargs[key] = value
    return cls(**kwargs)
