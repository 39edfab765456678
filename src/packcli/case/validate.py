"""Typed getters for case-file tables. Each either returns a clean value or raises
:class:`InputError` naming the file and the dotted field, so a user sees exactly one line that
says where to look. Strings are only accepted from allow-listed patterns: nothing free-form from a
case file can later reach a LIGGGHTS deck or a file name.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from ..errors import InputError, excerpt, is_control

_MISSING = object()

# Identifiers that may end up in file names, deck variables or table keys.
NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")
# DEM model names name files and results folders: lower case only, so that no two models share
# a folder on a case-insensitive file system (Cohesive.toml and cohesive.toml once did)
MODEL_RE = re.compile(r"^[a-z][a-z0-9_]{0,63}$")
SLUG_RE = re.compile(r"^[a-z0-9][a-z0-9._-]{0,63}$")
LABEL_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9:._+-]{0,31}$")


def slug(text: str) -> str:
    """A file-name-safe form of a label or model spec (run folders, output folders)."""
    s = re.sub(r"[^a-z0-9._-]+", "-", text.lower()).strip("-")
    return s[:80] or "x"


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
        raise InputError(f"must be a number (got {excerpt(value) if isinstance(value, str) else _short(value)})",
                         file=file, field=field)
    try:
        x = float(value)
    except OverflowError:  # an integer of hundreds of digits
        x = math.inf
    if not math.isfinite(x):
        raise InputError(f"must be finite (got {_short(value)})", file=file, field=field)
    return x


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:20] + "..." + f" ({len(text)} characters)"


def get_int(table, key, *, file, field, default=_MISSING, lo=None, hi=None) -> int:
    """An integer: 2.7 is refused, not truncated; 3.0 is accepted as 3."""
    x = get_number(table, key, file=file, field=field, default=default, lo=lo, hi=hi)
    if x is default and default is not _MISSING:
        return x
    if x != int(x):
        raise InputError(f"must be a whole number (got {x:g})", file=file, field=_path(field, key))
    return int(x)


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
    """Reject control characters (C0, DEL and C1) always, and anything outside ``pattern`` when
    given."""
    if any(is_control(c) for c in v):
        raise InputError("must not contain newlines or control characters", file=file, field=field)
    if pattern is not None and not pattern.fullmatch(v):
        raise InputError(f"{excerpt(v)} is not allowed here (pattern {pattern.pattern})", file=file, field=field)
    return v


def case_path(root: Path, name: str, *, file, field) -> Path:
    """A file a case names: a relative path that stays inside the case folder. A symlink is
    followed only if it resolves inside the case folder too; nothing else is ever read because a
    case said so."""
    check_text(name, file=file, field=field)
    p = Path(name)
    if not name or p.is_absolute():
        raise InputError(f"{excerpt(name)}: must be a path relative to the case folder", file=file, field=field)
    if ".." in p.parts:
        raise InputError(f"{excerpt(name)}: must not leave the case folder ('..')", file=file, field=field)
    full = Path(root) / p
    try:
        inside = full.resolve().is_relative_to(Path(root).resolve())
    except (OSError, RuntimeError):  # a symlink loop
        inside = False
    if not inside:
        raise InputError(f"{excerpt(name)}: is a symlink that leads out of the case folder", file=file, field=field)
    return full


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
