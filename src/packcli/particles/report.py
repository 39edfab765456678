"""Tables that describe a case's particles: each powder's PSD fit, and each mixture's
number-weighted radius moments beside any tabulated ones (the paper's Table 3)."""

from __future__ import annotations

from ..models.desmond import mixture_moments_from_psd


def powder_rows(case):
    rows = []
    for p in case.powders.values():
        row = dict(powder=p.name, psd=p.psd.describe(),
                   d10_um=p.psd.d_value(0.1), d50_um=p.psd.d_value(0.5), d90_um=p.psd.d_value(0.9),
                   number_mean_diameter_um=p.psd.number_moment(1))
        if p.fit is not None:
            row["fit_rms_log_error"] = p.fit.rms_log_error
            row["fit_max_relative_error"] = p.fit.max_relative_error
        rows.append(row)
    return rows


def mixture_rows(case):
    ours = mixture_moments_from_psd(case)
    table = {}
    if case.moments_table is not None:
        table = {r.mixture: r for r in case.moments_table.itertuples()}
    rows = []
    for lab, m in ours.items():
        row = dict(mixture=lab, mean_radius_um=m.mean_radius_um, polydispersity=m.polydispersity,
                   skewness=m.skewness,
                   number_fraction_first=m.number_fractions[0] if m.number_fractions else 1.0)
        t = table.get(lab)
        if t is not None:
            row.update(table_mean_radius_um=t.mean_radius_um, table_polydispersity=t.polydispersity,
                       table_skewness=t.skewness)
        rows.append(row)
    return rows
