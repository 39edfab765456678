"""Typed getters for case-file tables. Each either returns a clean value or raises
:class:`InputError` naming the file and the dotted field, so a user sees exactly one line that
says where to look. Strings are only accepted from allow-listed patterns: nothing free-form from a
case file can later reach a LIGGGHTS deck or a file name.
"""

from __future__ import annotations

import math
import re

from ..errors import InputError

_MISSING = object()

# Identifiers that may end up in file names, deck variables or table keys.
NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")
SLUG_RE = re.compile(r"^[a-z0-9][a-z0-9._-]{0,63}$")
LABEL_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9:._+-]{0,31}$")


def _path(field: str, key: str) -> str:
    return f"{field}.{key}" if field else key


def get(table: dict, key: str, *, file, field: str, default=_MISSING):
    if not isinstance(table, dict):
        raise InputError("must be a table", file=file, field=field or None)
    if key not in table:
        if default is _MISSING:
            raise InputError("missing", file=file, field=_path(field, key))
        return default
    return table[key]


def as_number(value, *, file, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"must be a number (got {value!r})", file=file, field=field)
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"must be finite (got {value!r})", file=file, field=field)
    return x


def get_number(table, key, *, file, field, default=_MISSING, lo=None, hi=None) -> float:
    v = get(table, key, file=file, field=field, default=default)
    if v is default and default is not _MISSING:
        return v
    x = as_number(v, file=file, field=_path(field, key))
    if lo is not None and x < lo:
        raise InputError(f"must be >= {lo:g} (got {x:g})", file=file, field=_path(field, key))
    if hi is not None and x > hi:
        raise InputError(f"must be <= {hi:g} (got {x:g})", file=file, field=_path(field, key))
    return x


def get_positive(table, key, *, file, field, default=_MISSING) -> float:
    v = get(table, key, file=file, field=field, default=default)
    if v is default and default is not _MISSING:
        return v
    x = as_number(v, file=file, field=_path(field, key))
    if x <= 0:
        raise InputError(f"must be positive (got {x:g})", file=file, field=_path(field, key))
    return x


def get_str(table, key, *, file, field, default=_MISSING, pattern: re.Pattern | None = None) -> str:
    v = get(table, key, file=file, field=field, default=default)
    if v is default and default is not _MISSING:
        return v
    if not isinstance(v, str):
        raise InputError(f"must be a string (got {v!r})", file=file, field=_path(field, key))
    check_text(v, file=file, field=_path(field, key), pattern=pattern)
    return v


def check_text(v: str, *, file, field, pattern: re.Pattern | None = None) -> str:
    """Reject control characters always, and anything outside ``pattern`` when given."""
    if any(ord(c) < 32 and c != "\t" for c in v):
        raise InputError("must not contain newlines or control characters", file=file, field=field)
    if pattern is not None and not pattern.match(v):
        raise InputError(f"{v!r} is not allowed here (pattern {pattern.pattern})", file=file, field=field)
    return v


def get_choice(table, key, choices, *, file, field, default=_MISSING) -> str:
    v = get(table, key, file=file, field=field, default=default)
    if v not in choices:
        raise InputError(f"must be one of {', '.join(choices)} (got {v!r})", file=file, field=_path(field, key))
    return v


def get_table(table, key, *, file, field, default=_MISSING) -> dict:
    v = get(table, key, file=file, field=field, default=default)
    if not isinstance(v, dict):
        raise InputError("must be a table", file=file, field=_path(field, key))
    return v


def check_keys(table: dict, allowed, *, file, field):
    """Unknown keys are errors, not silently ignored: a typo must not become a default."""
    for k in table:
        if k not in allowed:
            raise InputError(f"unknown key {k!r} (allowed: {', '.join(sorted(allowed))})",
                             file=file, field=_path(field, k))


def named_tables(table: dict, prefix: str, *, file):
    """Yield (name, sub-table, dotted field) for a table of named sub-tables, each name an
    identifier and each value a table."""
    for name, spec in table.items():
        fld = f"{prefix}.{name}"
        check_text(name, file=file, field=fld, pattern=NAME_RE)
        if not isinstance(spec, dict):
            raise InputError("must be a table", file=file, field=fld)
        yield name, spec, fld
