"""A powder's PSD as a case file gives it (``[powders.NAME.psd]``): D-values fitted by a
log-normal, a log-normal, one size, or a table; checked against what a powder can be. The PSD
mathematics is in packcli.particles.psd, which knows nothing of case files."""

from __future__ import annotations

import math

from ..errors import InputError
from ..particles.psd import (
    BASES,
    MAX_SIGMA,
    MAX_SIZE_UM,
    LogNormal,
    Monodisperse,
    fit_lognormal,
)
from .tables import read_psd_table
from .validate import get_choice, get_positive, get_str


def psd_from_spec(spec: dict, *, file: str, field: str, base_dir=None):
    """Build a PSD from a validated case-file table (see docs/case-format.md)."""
    kind = get_choice(spec, "kind", ("d-values", "lognormal", "monodisperse", "table"), file=file, field=field)

    def size(key):
        d = get_positive(spec, key, file=file, field=field)
        if d > MAX_SIZE_UM:
            raise InputError(f"{d:g} um is not a powder particle (limit {MAX_SIZE_UM:g} um)", file=file,
                             field=f"{field}.{key}")
        return d

    def check_sigma(sig, where):
        if sig > MAX_SIGMA:
            raise InputError(f"sigma of ln D = {sig:.3g} is wider than any powder (limit {MAX_SIGMA:g}: "
                             f"D90/D10 = {math.exp(2 * 1.2816 * MAX_SIGMA):.0f})", file=file, field=where)
        return sig

    if kind == "monodisperse":
        return Monodisperse(size("diameter_um")), None
    basis = get_choice(spec, "basis", BASES, file=file, field=field, default="volume")
    if kind == "lognormal":
        return LogNormal(size("median_um"), check_sigma(get_positive(spec, "sigma", file=file, field=field),
                                                         f"{field}.sigma"), basis), None
    if kind == "d-values":
        keys = [k for k in spec if k.startswith("d") and k.endswith("_um") and k[1:-3].isdigit()]
        if len(keys) < 2:
            raise InputError("needs at least two D-values such as d10_um, d50_um, d90_um", file=file, field=field)
        dv = {}
        for k in sorted(keys, key=lambda s: int(s[1:-3])):
            pct = int(k[1:-3])
            if not 0 < pct < 100:
                raise InputError(f"percentile must be between 0 and 100 (got {pct})", file=file, field=f"{field}.{k}")
            dv[pct / 100.0] = size(k)
        items = sorted(dv.items())
        for (p1, d1), (p2, d2) in zip(items, items[1:]):
            if d2 <= d1:
                raise InputError(f"D{round(p1*100)} ({d1:g}) must be smaller than D{round(p2*100)} ({d2:g})",
                                 file=file, field=f"{field}.d{round(p1*100)}_um")
        fit = fit_lognormal(dv, basis)
        check_sigma(fit.psd.sigma, field)
        return fit.psd, fit
    # kind == "table": a CSV with columns size_um and cumulative (undersize, on basis)
    path = get_str(spec, "file", file=file, field=field)
    return read_psd_table(path, basis, base_dir=base_dir, file=file, field=f"{field}.file"), None
