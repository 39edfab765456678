"""``packcli report``: one self-contained HTML page (figures embedded as base64 PNG) with the
measurements against every model in the ledger, the residual map (mixture x observable,
coloured by z), the latest diagnosis and the ledger's error plot."""

from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path

import numpy as np

from . import __version__


def _png(fig) -> str:
    from .plots import plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


def residual_map(points, model: str):
    from .plots import plt

    g = points[points.model == model]
    mixes = list(dict.fromkeys(g.mixture))
    obs = list(dict.fromkeys(g.observable))
    z = np.full((len(obs), len(mixes)), np.nan)
    for r in g.itertuples():
        z[obs.index(r.observable), mixes.index(r.mixture)] = r.z
    fig, ax = plt.subplots(figsize=(1.0 + 0.7 * len(mixes), 1.0 + 0.5 * len(obs)))
    lim = max(3.0, float(np.nanmax(np.abs(z))) if np.isfinite(z).any() else 3.0)
    im = ax.imshow(z, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
    ax.set_xticks(range(len(mixes)), mixes, fontsize=8)
    ax.set_yticks(range(len(obs)), obs, fontsize=8)
    for i in range(len(obs)):
        for j in range(len(mixes)):
            if np.isfinite(z[i, j]):
                ax.text(j, i, f"{z[i, j]:+.1f}", ha="center", va="center", fontsize=7)
    fig.colorbar(im, ax=ax, label="z = (measured - model)/sigma")
    ax.set_title(model, fontsize=9)
    fig.tight_layout()
    return fig


def build_report(case, models=None) -> str:
    from . import ledger
    from .compare import compare, format_table
    from .errors import InputError
    from .models.registry import parse_model
    from .plots import comparison_figure

    df = ledger.read(case)
    specs = models or list(dict.fromkeys(df.model)) or ["desmond:moments=table"]
    usable = []
    for s in specs:
        try:
            m = parse_model(s)
            m.predict(case)
            usable.append(m)
        except InputError:
            continue
    parts = [f"<h1>packcli report: {html.escape(case.id)}</h1>",
             f"<p>{html.escape(case.title)}<br>packcli {__version__}; measurements: "
             f"{html.escape(', '.join(str(p) for p in case.measurement_files))}</p>"]
    if usable:
        c = compare(case, usable)
        first = case.components[0]
        for obs in c.points.observable.unique():
            parts.append(f"<h2>{html.escape(obs)}: measured vs every model</h2>")
            parts.append(f'<img src="{_png(comparison_figure(c.points, obs, xlabel=f"{first} mass fraction"))}">')
        parts.append("<h2>Residual map</h2>")
        for m in c.models:
            parts.append(f'<img src="{_png(residual_map(c.points, m))}">')
        parts.append("<h2>Per-point table and metrics</h2><pre>" + html.escape(format_table(c)) + "</pre>")
    diag = sorted(case.results_dir().glob("diagnose-*/diagnosis.json"), key=lambda p: p.stat().st_mtime)
    if diag:
        from .fileio import CONFIG_CAP, TABLE_CAP, read_regular, read_text

        try:
            d = json.loads(read_text(diag[-1], TABLE_CAP))
            model, sentence = str(d["model"]), str(d["sentence"])
        except (ValueError, KeyError, TypeError, RecursionError):
            raise InputError("is not a diagnosis packcli wrote: move it away or diagnose again",
                             file=str(diag[-1])) from None
        parts.append(f"<h2>Diagnosis of {html.escape(model)}</h2><p>{html.escape(sentence)}</p>")
        png = diag[-1].parent / "diagnosis.png"
        if png.exists():
            raw = read_regular(png, 16 * CONFIG_CAP)
            parts.append('<img src="data:image/png;base64,' + base64.b64encode(raw).decode() + '">')
    if len(df):
        parts.append("<h2>Error ledger</h2>")
        parts.append(f'<img src="{_png(ledger.history_figure(df, case.id))}">')
        parts.append(df[["entry", "created", "model", "observable", "subset", "n", "rmse", "unit"]]
                     .to_html(index=False, float_format=lambda x: f"{x:.3g}"))
    style = "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}img{max-width:100%}</style>"
    return f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(case.id)}</title>{style}" \
           f"</head><body>{''.join(parts)}</body></html>\n"


def write_report(case, out: Path | None = None, models=None) -> Path:
    from .fileio import write_text

    out = Path(out) if out else case.results_dir() / "report.html"
    case.refuse_overwriting_inputs([out])
    write_text(out, build_report(case, models))
    return out
