"""Read a finished run's dumps into observables (raw dump parsing is in packcli.io, the physics
in packcli.analysis; this module only connects them per experiment)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.checks import HAUSNER_RANGE, PF_RANGE, check_inside, check_population, check_value
from ..analysis.packing import Container, bulk_packing_fraction, core_packing_fraction
from ..io.liggghts_dump import inserted_count, read_dump

ROW_BYTES = 200  # a dump row (id type x y z radius at 9 digits) is under 80 bytes


def dump_cap(meta: dict, frames: int) -> int:
    """Bytes of dump text a run can write: ``frames`` frames of at most four times the particles
    it was sized for (the insertion lands near the estimate)."""
    return frames * ((4 * int(meta["estimated_particles"]) + 1000) * ROW_BYTES + 4096)


def read_frames(folder: Path, meta: dict, name: str, frames: int = 1) -> list:
    return read_dump(Path(folder) / name, cap=dump_cap(meta, frames))


def _container(meta) -> Container:
    g = meta["geometry"]
    if g.get("container") == "periodic":
        h = g["half_side_m"]
        return Container("periodic", xlo=-h, xhi=h, ylo=-h, yhi=h, floor=0.0)
    return Container("cylinder", radius=g["container_radius_m"], floor=0.0)


def rendered_radii(meta) -> list[float]:
    return [0.5 * c["diameter_m"] for c in meta["classes"]]


def check_bed(frame, meta, inserted: int, where: str):
    """A fill or tap bed: every particle inserted is there once, with a rendered radius, inside
    the container (lost atoms end a fill or tap run, so the count is exact)."""
    g = meta["geometry"]
    x, y, z, r = frame.spheres()
    check_population(frame.col("id"), r, radii=rendered_radii(meta), expected=inserted, exact=True, where=where)
    periodic = g.get("container") == "periodic"
    check_inside(x, y, z, r, kind="periodic" if periodic else "cylinder",
                 half_width=g["half_side_m"] if periodic else g["container_radius_m"], floor=0.0,
                 top=g["lid_z_m"], where=where)


def _packing(frame, container, where):
    x, y, z, r = frame.spheres()
    bulk = bulk_packing_fraction(x, y, z, r, container)
    core = core_packing_fraction(x, y, z, r, container, bed_height=bulk["bed_height"])
    check_value("bulk PF", bulk["pf"], *PF_RANGE, where)
    check_value("PF of the whole bed", bulk["pf_total"], *PF_RANGE, where)
    if core["pf"] == core["pf"]:  # no core window in a small bed is "no value", not a failure
        check_value("core PF", core["pf"], *PF_RANGE, where)
    return bulk, core


def read_fill(folder: Path, meta: dict) -> dict:
    c = _container(meta)
    inserted = inserted_count(folder)
    frame = read_frames(folder, meta, "fill.dump")[-1]
    where = f"{Path(folder) / 'fill.dump'}"
    check_bed(frame, meta, inserted, where)
    bulk, core = _packing(frame, c, where)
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
    taps = meta["protocol"]["taps"]
    frames = read_frames(folder, meta, "taps.dump", taps)
    where = f"{Path(folder) / 'taps.dump'}"
    if len(frames) != taps:
        from ..errors import ReadError

        raise ReadError(f"{where}: {len(frames)} frames for {taps} taps")
    for i, f in enumerate(frames, start=1):
        check_bed(f, meta, out["particles"], f"{where} (tap {i})")
    curve = np.array([check_value("tap PF", bulk_packing_fraction(*f.spheres(), c)["pf"], *PF_RANGE,
                                  f"{where} (tap {i})") for i, f in enumerate(frames, start=1)])
    last, core = _packing(frames[-1], c, where)
    tap_pf = float(curve[-1])
    check_value("Hausner ratio", tap_pf / out["bulk_pf"], *HAUSNER_RANGE, where)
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
