"""Read a finished run's dumps into observables (raw dump parsing is in packcli.io, the physics
in packcli.analysis; this module only connects them per experiment)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.packing import Container, bulk_packing_fraction, core_packing_fraction
from ..io.liggghts_dump import read_dump


def _container(meta) -> Container:
    g = meta["geometry"]
    if g.get("container") == "periodic":
        h = g["half_side_m"]
        return Container("periodic", xlo=-h, xhi=h, ylo=-h, yhi=h, floor=0.0)
    return Container("cylinder", radius=g["container_radius_m"], floor=0.0)


def _packing(frame, container):
    x, y, z, r = frame.spheres()
    bulk = bulk_packing_fraction(x, y, z, r, container)
    core = core_packing_fraction(x, y, z, r, container, bed_height=bulk["bed_height"])
    return bulk, core


def read_fill(folder: Path, meta: dict) -> dict:
    c = _container(meta)
    frame = read_dump(Path(folder) / "fill.dump")[-1]
    bulk, core = _packing(frame, c)
    return {"bulk_pf": bulk["pf"], "bulk_total_pf": bulk["pf_total"], "bulk_core_pf": core["pf"],
            "bulk_core_pf_sem": core["sem"],
            "bed_height_m": bulk["bed_height"], "particles": bulk["n"],
            "bed_height_diameters": bulk["bed_height"] / max(cl["diameter_m"] for cl in meta["classes"])}


def levelling(curve: np.ndarray) -> float:
    """How far a compaction curve had levelled off: PF change over its last quarter of taps
    (percentage points; small = levelled)."""
    if len(curve) < 4:
        return float("nan")
    k = max(1, len(curve) // 4)
    return float(100.0 * (curve[-1] - curve[-1 - k]))


def read_tap(folder: Path, meta: dict) -> dict:
    out = read_fill(folder, meta)
    c = _container(meta)
    frames = read_dump(Path(folder) / "taps.dump")
    taps = meta["protocol"]["taps"]
    if len(frames) != taps:
        from ..errors import ReadError

        raise ReadError(f"{folder}/taps.dump: {len(frames)} frames for {taps} taps")
    curve = np.array([bulk_packing_fraction(*f.spheres(), c)["pf"] for f in frames])
    last, core = _packing(frames[-1], c)
    tap_pf = float(curve[-1])
    out.update({
        "tap_pf": tap_pf, "tap_total_pf": last["pf_total"], "tap_core_pf": core["pf"], "tap_core_pf_sem": core["sem"],
        "taps": taps, "compaction_curve": curve.tolist(), "levelling_points": levelling(curve),
        "hausner_ratio": tap_pf / out["bulk_pf"], "carr_index": 100.0 * (1.0 - out["bulk_pf"] / tap_pf),
    })
    return out


def read_results(folder: Path, meta: dict) -> dict:
    exp = meta["experiment"]
    if exp == "fill":
        return read_fill(folder, meta)
    if exp == "tap":
        return read_tap(folder, meta)
    if exp == "repose":
        from .funnel import read_repose

        return read_repose(folder, meta)
    raise ValueError(exp)


# observables each experiment yields (what compare can use)
OBSERVABLES = {"fill": ("bulk_pf",), "tap": ("bulk_pf", "tap_pf"), "repose": ("repose_deg",)}
