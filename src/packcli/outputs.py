"""Write a comparison to disk: tidy CSV of the points, JSON of the metrics, one PNG figure per
observable. Output folders are named by slugs, never by raw model specs (no colons or spaces)."""

from __future__ import annotations

from pathlib import Path

from . import __version__
from .case.validate import slug
from .fileio import dumps
from .plots import comparison_figure, png_bytes


def default_compare_dir(case, model_names) -> Path:
    return case.results_dir() / ("compare-" + "+".join(slug(m) for m in model_names))


def metrics_document(c, case) -> dict:
    return {
        "case": case.id,
        "packcli_version": __version__,
        "residual": "measured - predicted",
        "measurement_files": [str(p) for p in case.measurement_files],
        "models": c.metrics,
        "outcomes": c.outcomes or [],
    }


def comparison_files(c, case, out_dir: Path, *, plot: bool = True) -> dict[str, tuple[Path, bytes]]:
    """What a comparison writes, as bytes: points.csv, metrics.json and one PNG per observable
    (written together by the caller, all or none)."""
    out_dir = Path(out_dir)
    files = {"points": (out_dir / "points.csv", c.points.to_csv(index=False, float_format="%.6g").encode()),
             "metrics": (out_dir / "metrics.json", dumps(metrics_document(c, case)).encode())}
    if plot:
        first = case.components[0]
        for obs in c.points.observable.unique():
            fig = comparison_figure(c.points, obs, xlabel=f"{first} mass fraction", title=f"{case.id}: {obs}")
            files[f"figure_{obs}"] = (out_dir / f"{slug(obs)}.png", png_bytes(fig))
    return files
