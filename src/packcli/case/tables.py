"""Readers for the small CSV tables a case brings: measurements, tabulated model predictions,
tabulated moments and tabulated PSDs. Every cell is validated; an error names the file, the line
and the column.

Measurement schema (long format, one observation a row)::

    mixture,observable,value,uncertainty,source
    5:3,tap_pf,0.7386,,Table 2
    8:0,repose_deg,42.07,0.97,Section 3 text

``uncertainty`` is 1 sigma in the unit of ``value``; empty means the case's default for that
observable. A ``repose_deg`` value may be ``no_flow``: the powder did not flow out of the funnel
(an outcome, not a number). Lines starting with ``#`` are comments (use them for provenance).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError, excerpt
from ..fileio import TABLE_CAP, read_text
from ..observables import OBSERVABLES
from ..particles.psd import MAX_SIZE_UM, Tabulated
from .validate import case_path, check_text

# outcomes that may stand in the value column instead of a number
OUTCOMES = {"repose_deg": ("no_flow",)}


def _open_rows(path: Path, *, required, optional=(), file_label=None):
    """Yield (line_number, dict) for each data row; check the header first."""
    label = file_label or str(path)

    def fail(message):
        return InputError(message, file=label)

    text = read_text(path, TABLE_CAP, error=fail)
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError("is empty (no header row)", file=label)
    reader = csv.reader(io.StringIO("\n".join(ln for _, ln in lines)))
    try:
        rows = list(reader)
    except csv.Error as exc:
        raise InputError(f"is not valid CSV ({exc})", file=label) from None
    header = [h.strip() for h in rows[0]]
    for col in required:
        if col not in header:
            raise InputError(f"missing column {col!r} (header: {excerpt(','.join(header))})", file=label)
    allowed = set(required) | set(optional)
    for col in header:
        if col not in allowed:
            raise InputError(f"unknown column {excerpt(col)} (allowed: {', '.join(sorted(allowed))})", file=label)
    if len(set(header)) != len(header):
        raise InputError("duplicate column names in header", file=label)
    out = []
    for (lineno, _), row in zip(lines[1:], rows[1:]):
        if len(row) != len(header):
            raise InputError(f"line {lineno}: has {len(row)} fields, header has {len(header)}", file=label)
        out.append((lineno, {h: c.strip() for h, c in zip(header, row)}))
    if not out:
        raise InputError("has a header but no data rows", file=label)
    return out


def _number(cell: str, *, label, lineno, col, allow_empty=False):
    if cell == "" and allow_empty:
        return math.nan
    try:
        x = float(cell)
    except ValueError:
        raise InputError(f"line {lineno}: column {col}: not a number ({excerpt(cell)})", file=label) from None
    if not math.isfinite(x):
        raise InputError(f"line {lineno}: column {col}: must be finite ({excerpt(cell)})", file=label)
    return x


def read_observations(path: Path, mixtures, *, file_label=None) -> pd.DataFrame:
    """Read a long-format observation table (measurements, or a tabulated model's predictions).

    ``mixtures`` is the collection of labels the case defines; anything else is an error.
    Returns columns mixture, observable, value, uncertainty (NaN = default), source, line.
    """
    label = file_label or str(path)
    rows = _open_rows(path, required=("mixture", "observable", "value"),
                      optional=("uncertainty", "source"), file_label=label)
    recs = []
    seen = set()
    for lineno, r in rows:
        mix = r["mixture"]
        if mix not in mixtures:
            check_text(mix, file=label, field=f"line {lineno}: column mixture")
            raise InputError(f"line {lineno}: column mixture: {excerpt(mix)} is not a mixture of this case "
                             f"(defined: {', '.join(mixtures)})", file=label)
        obs = r["observable"]
        if obs not in OBSERVABLES:
            raise InputError(f"line {lineno}: column observable: unknown observable {excerpt(obs)} "
                             f"(known: {', '.join(OBSERVABLES)})", file=label)
        o = OBSERVABLES[obs]
        outcome = ""
        if r["value"].lower() in OUTCOMES.get(obs, ()):
            # a physical outcome that is not a number (a powder that did not flow out of the funnel)
            outcome, value = r["value"].lower(), math.nan
        else:
            value = _number(r["value"], label=label, lineno=lineno, col="value")
        if not outcome and not (o.lo <= value <= o.hi):
            hint = " (packing fractions are fractions 0-1, not percent)" if o.is_packing_fraction and value > 1 else ""
            raise InputError(f"line {lineno}: column value: {value:g} outside {o.lo:g}..{o.hi:g} for {obs}{hint}",
                             file=label)
        unc = _number(r.get("uncertainty", ""), label=label, lineno=lineno, col="uncertainty", allow_empty=True)
        if not math.isnan(unc) and unc <= 0:
            raise InputError(f"line {lineno}: column uncertainty: must be positive or empty (got {unc:g})",
                             file=label)
        source = r.get("source", "")
        check_text(source, file=label, field=f"line {lineno}: column source")
        key = (mix, obs)
        if key in seen:
            raise InputError(f"line {lineno}: duplicate observation of {obs} for mixture {mix}", file=label)
        seen.add(key)
        recs.append(dict(mixture=mix, observable=obs, value=value, uncertainty=unc, source=source, outcome=outcome,
                         line=lineno))
    return pd.DataFrame.from_records(recs)


def read_moments_table(path: Path, mixtures, *, file_label=None) -> pd.DataFrame:
    """Tabulated radius moments (e.g. the paper's Table 3): mixture, mean_radius_um,
    polydispersity, skewness."""
    label = file_label or str(path)
    cols = ("mixture", "mean_radius_um", "polydispersity", "skewness")
    rows = _open_rows(path, required=cols, optional=("source",), file_label=label)
    recs = []
    for lineno, r in rows:
        if r["mixture"] not in mixtures:
            raise InputError(f"line {lineno}: column mixture: {excerpt(r['mixture'])} is not a mixture of this case",
                             file=label)
        rec = {"mixture": r["mixture"]}
        for c in cols[1:]:
            rec[c] = _number(r[c], label=label, lineno=lineno, col=c)
        if rec["mean_radius_um"] <= 0 or rec["polydispersity"] < 0:
            raise InputError(f"line {lineno}: mean radius must be positive and polydispersity >= 0", file=label)
        recs.append(rec)
    return pd.DataFrame.from_records(recs)


def read_psd_table(path_str: str, basis: str, *, base_dir, file, field):
    """A tabulated PSD: columns size_um and cumulative (undersize fraction, 0-1 or percent)."""
    path = case_path(Path(base_dir), path_str, file=file, field=field) if base_dir is not None else Path(path_str)
    rows = _open_rows(path, required=("size_um", "cumulative"), file_label=str(path))
    sizes = np.array([_number(r["size_um"], label=str(path), lineno=n, col="size_um") for n, r in rows])
    cum = np.array([_number(r["cumulative"], label=str(path), lineno=n, col="cumulative") for n, r in rows])
    if np.any(sizes <= 0) or np.any(np.diff(sizes) <= 0):
        raise InputError("size_um must be positive and strictly increasing", file=str(path))
    if sizes.max() > MAX_SIZE_UM or sizes.min() < 1e-3:
        raise InputError(f"size_um must lie between 0.001 and {MAX_SIZE_UM:g} um", file=str(path))
    if np.any(np.diff(cum) < 0) or cum[0] < 0:
        raise InputError("cumulative must be non-negative and non-decreasing", file=str(path))
    top = 100.0 if cum[-1] > 1.0 + 1e-9 else 1.0
    if abs(cum[-1] - top) > 0.02 * top:
        raise InputError(f"cumulative must end at 1 (or 100 %), got {cum[-1]:g}", file=str(path))
    return Tabulated.from_cumulative(sizes, cum, basis)
