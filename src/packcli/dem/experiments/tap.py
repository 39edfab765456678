"""Tap settling (tap density): the fill, then N taps in the container frame — lifting by h and
dropping is a free fall of cup and powder together, then the cup stops: every particle hits at
v = sqrt(2 g h) (ASTM B527: 3 mm). Tap PF after the last tap, the compaction curve, Hausner
ratio and Carr index (``[dem.tap]``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...analysis.checks import HAUSNER_RANGE, PF_RANGE, check_value
from ...analysis.packing import bulk_packing_fraction
from ...errors import ReadError
from .base import meta_number, read_frames, volume_weights
from .fill import (
    BED_GEOMETRY,
    Fill,
    bed_layout,
    check_bed,
    container,
    packing,
    read_fill,
)

MAX_TAPS = 10000  # as [dem.tap] taps


def levelling(curve: np.ndarray) -> float:
    """How far a compaction curve had levelled off: PF change over its last quarter of taps
    (percentage points; small = levelled)."""
    if len(curve) < 4:
        return float("nan")
    k = max(1, len(curve) // 4)
    return float(100.0 * (curve[-1] - curve[-1 - k]))


def read_tap(folder: Path, meta: dict) -> dict:
    out = read_fill(folder, meta)
    box = container(meta)
    taps = meta["protocol"]["taps"]
    frames = read_frames(folder, meta, "taps.dump", taps)
    where = f"{Path(folder) / 'taps.dump'}"
    if len(frames) != taps:
        raise ReadError(f"{where}: {len(frames)} frames for {taps} taps")
    for i, f in enumerate(frames, start=1):
        check_bed(f, meta, out["particles"], f"{where} (tap {i})")
    curve = np.array([check_value("tap PF", bulk_packing_fraction(*f.spheres(), box,
                                                                  weights=volume_weights(meta, f.col("radius")))["pf"],
                                  *PF_RANGE, f"{where} (tap {i})") for i, f in enumerate(frames, start=1)])
    last, core = packing(frames[-1], box, where, meta)
    tap_pf = float(curve[-1])
    check_value("Hausner ratio", tap_pf / out["bulk_pf"], *HAUSNER_RANGE, where)
    out.update({
        "tap_pf": tap_pf, "tap_total_pf": last["pf_total"], "tap_core_pf": core["pf"], "tap_core_pf_sem": core["sem"],
        "taps": taps, "compaction_curve": curve.tolist(), "levelling_points": levelling(curve),
        "hausner_ratio": tap_pf / out["bulk_pf"], "carr_index": 100.0 * (1.0 - out["bulk_pf"] / tap_pf),
    })
    return out


class Tap(Fill):
    def layout(self, case, settings, d_max, density, apparatus):
        return bed_layout(case, settings, d_max, density, taps=int(settings.taps), apparatus=apparatus)

    def stages(self, protocol):
        return ["fill"] + [f"tap{i}" for i in range(1, int(protocol["taps"]) + 1)]

    def check_meta(self, meta, file):
        super().check_meta(meta, file)
        meta_number(meta["protocol"], "taps", 1, MAX_TAPS, True, file=file, field="protocol")

    def read_results(self, folder, meta):
        return read_tap(folder, meta)


TAP = Tap(name="tap", template="tap_settling.lmp.j2", observables=("bulk_pf", "tap_pf"),
          result_columns=("bulk_pf", "bulk_core_pf", "tap_pf", "tap_core_pf", "hausner_ratio", "carr_index"),
          geometry_keys=BED_GEOMETRY)
