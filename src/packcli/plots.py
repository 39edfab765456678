"""Figures. matplotlib with the Agg backend (no display needed); every function returns the
Figure and the caller saves it atomically."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .observables import OBSERVABLES, display  # noqa: E402

MARKERS = "osD^v<>p*h"


def comparison_figure(points, observable: str, *, xlabel: str, title: str = ""):
    """Measured points with error bars and one line per model; residual panel below."""
    scale, unit = display(observable)
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(9.5, 6.5), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1.4]})
    pts = points[points.observable == observable]
    meas = pts.drop_duplicates("mixture").sort_values("x")
    ax.errorbar(meas.x, meas.measured * scale, yerr=meas.sigma * scale, fmt="ko", capsize=3,
                label="measured", zorder=5)
    for i, (model, g) in enumerate(pts.groupby("model", sort=False)):
        g = g.sort_values("x")
        mk = MARKERS[i % len(MARKERS)]
        line, = ax.plot(g.x, g.predicted * scale, marker=mk, ls="-", label=model, alpha=0.85)
        err = g.sigma_predicted if "sigma_predicted" in g else None
        if err is not None and (err > 0).any():  # a DEM prediction's own error (compare.py)
            ax.errorbar(g.x, g.predicted * scale, yerr=err * scale, fmt="none", ecolor=line.get_color(),
                        capsize=2, alpha=0.85)
        out = g[~g.in_range.astype(bool)]
        if len(out):
            ax.plot(out.x, out.predicted * scale, ls="none", marker=mk, mfc="white", mec=line.get_color(),
                    ms=9, label=f"{model} (outside range)")
        axr.plot(g.x, g.residual * scale, marker=mk, ls="-", color=line.get_color())
    axr.fill_between(meas.x, -meas.sigma * scale, meas.sigma * scale, color="0.85", label="±1σ")
    axr.axhline(0, color="k", lw=0.8)
    if OBSERVABLES[observable].is_packing_fraction:
        # a packing fraction outside 0..1 is off the physical scale: clip the view, not the data
        lo, hi = ax.get_ylim()
        ax.set_ylim(max(lo, 0.0), min(hi, 1.0 * scale))
    u = f" [{unit}]" if unit else ""
    ax.set_ylabel(f"{OBSERVABLES[observable].description}{u}")
    axr.set_ylabel(f"measured − model{u}")
    axr.set_xlabel(xlabel)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axr.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)
    axr.grid(alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def png_bytes(fig) -> bytes:
    """The figure as PNG bytes (closed after): for outputs written all or none."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, dpi=110, format="png")
    plt.close(fig)
    return buf.getvalue()


def save(fig, path):
    from .fileio import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path
