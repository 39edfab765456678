"""Tap settling (tap density): the fill, then taps in the container frame — lifting by h and
dropping is a free fall of cup and powder together, then the cup stops: every particle hits at
v = sqrt(2 g h). The lab taps until the volume stops changing (ASTM B527 / ISO 3953), so the deck
taps until its compaction curve levels off or the cap (``[dem.tap]``, dem_table.py: the stroke
and why), and the tap PF is the plateau of the fitted compaction law
(packcli.analysis.compaction), the last measured bed beside it; with the Hausner ratio, the Carr
index and how far tapping has un-mixed the bed (coarse fraction, top third - bottom third)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...analysis.checks import HAUSNER_RANGE, PF_RANGE, check_value
from ...analysis.compaction import fit_compaction
from ...analysis.packing import bulk_packing_fraction
from ...case.dem_table import MAX_TAPS
from ...errors import InputError, ReadError
from ...io.liggghts_dump import printed_lines
from .base import meta_number, read_frames, volume_weights
from .fill import (
    BED_GEOMETRY,
    MIN_WINDOWS,
    Fill,
    bed_layout,
    bed_order,
    bed_segregation,
    bed_within_run_se,
    check_bed,
    container,
    packing,
    read_fill,
)

# what the cost forecast expects before a case has runs of its own: at the default stroke (half
# the finest D50) the paper case's beds levelled after 40-60 taps (7:1, 8:0 and 0:8 ran to the
# quick cap of 60), the test case's 1:1 after 60 and its one-size coarse bed after 90
EXPECTED_TAPS = 50


def levelling(curve: np.ndarray) -> float:
    """How far a compaction curve had levelled off: PF change over its last quarter of points
    (percentage points; small = levelled)."""
    if len(curve) < 4:
        return float("nan")
    k = max(1, len(curve) // 4)
    return float(100.0 * (curve[-1] - curve[-1 - k]))


def stop_tap(folder: Path, protocol: dict, where: str) -> int:
    """The tap the deck stopped on when the plateau rule held (0: it tapped to the cap)."""
    lines = printed_lines(folder, "taps_done")
    try:
        n = int(float(lines[-1][0]))
    except (IndexError, ValueError):
        raise ReadError(f"{where}: the deck printed no 'PACKCLI taps_done' line") from None
    if n != 0 and n not in protocol["check_taps"]:
        raise ReadError(f"{where}: the deck says it stopped at tap {n}, where its rule is never tested")
    return n


def read_tap(folder: Path, meta: dict) -> dict:
    out = read_fill(folder, meta)
    box = container(meta)
    p = meta["protocol"]
    where = f"{Path(folder) / 'taps.dump'}"
    stopped = stop_tap(folder, p, where)
    done = stopped or int(p["taps"])
    taps = [t for t in p["dump_taps"] if t <= done]
    frames = read_frames(folder, meta, "taps.dump", len(taps))
    if len(frames) != len(taps):
        raise ReadError(f"{where}: {len(frames)} frames for the {len(taps)} taps dumped up to tap {done}")
    curve, mixed = [], []
    for t, f in zip(taps, frames):
        check_bed(f, meta, out["particles"], f"{where} (tap {t})")
        r = f.col("radius")
        curve.append(check_value("tap PF", bulk_packing_fraction(*f.spheres(), box, weights=volume_weights(meta, r))["pf"],
                                 *PF_RANGE, f"{where} (tap {t})"))
        mixed.append(bed_segregation(f, meta))
    curve = np.array(curve)
    last, core = packing(frames[-1], box, where, meta)
    fit = fit_compaction(taps, curve, out["bulk_pf"])
    # the plateau where the law fixes one; else the bed as the last tap left it
    plateau = fit["ok"] and not fit["note"]
    tap_pf = check_value("tap PF (plateau of the compaction law)", fit["asymptote"], *PF_RANGE, where) \
        if plateau else float(curve[-1])
    hausner = check_value("Hausner ratio", tap_pf / out["bulk_pf"], *HAUSNER_RANGE, where)
    out.update({
        "tap_pf": tap_pf, "tap_pf_se": fit["asymptote_se"] if plateau else float("nan"),
        "tap_pf_basis": "plateau of the compaction law" if plateau else f"last tap ({fit['note']})",
        "tap_pf_last": float(curve[-1]), "tap_pf_last_sem": last["pf_sem"], "tap_total_pf": last["pf_total"],
        "tap_core_pf": core["pf"],
        "tap_core_pf_sem": core["sem"], "taps": done, "plateau_reached": bool(stopped),
        "compaction_taps": taps, "compaction_curve": curve.tolist(), "levelling_points": levelling(curve),
        "compaction_fit": fit,
        "tap_pf_last_columns": last["pf_columns"],
        "hausner_ratio": hausner,
        "hausner_ratio_se": hausner_se(hausner, out["bulk_pf_columns"], last["pf_columns"],
                                       fit["asymptote_se"] / tap_pf if plateau and math.isfinite(fit["asymptote_se"]) else 0.0),
        "carr_index": 100.0 * (1.0 - out["bulk_pf"] / tap_pf),
        # a one-size bed orders as it is tapped on (benchmarks/long_taps.py), which a powder with a
        # spread of sizes cannot: the share of crystal-like particles says how far it had
        "crystalline": bed_order(frames[-1], meta),
        "segregation": mixed[-1]["index"], "coarse_top": mixed[-1]["coarse_top"],
        "coarse_bottom": mixed[-1]["coarse_bottom"], "segregation_curve": [m["index"] for m in mixed],
    })
    return out


def hausner_se(hausner: float, poured_columns, tapped_columns, plateau_relative_se: float) -> float:
    """The Hausner ratio's own error in one run: the SE over the bed's four quadrant columns of
    each column's tapped over poured PF (relative, times the bed's ratio), and the compaction
    fit's relative error in quadrature where the tap PF is its plateau. A column that packs
    densely poured stays dense tapped (over the twins' tap runs the columns' poured and tapped
    PFs correlate with a median of about 0.9), so the two PFs' errors combined as if independent
    claimed 2.3-4.0 times the ratio's SD over six seeds of the test case's beds; these claim
    1.0-1.7 times it (benchmarks/seed_scatter.py, docs/results/bed-seed-scatter*.csv)."""
    b, t = np.asarray(poured_columns, float), np.asarray(tapped_columns, float)
    if len(b) < 2 or len(b) != len(t) or not np.all(b > 0):
        return float("nan")
    ratio = t / b
    return float(hausner * math.hypot(ratio.std(ddof=1) / math.sqrt(len(ratio)) / ratio.mean(), plateau_relative_se))


def check_taps_list(protocol: dict, key: str, taps: int, file: str, *, empty: bool):
    xs = protocol.get(key)
    if not isinstance(xs, list) or (not xs and not empty) or not all(isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= taps
                                           for x in xs) or xs != sorted(set(xs)):
        raise InputError(f"must be a rising list of tap numbers within 1..{taps}", file=file, field=f"protocol.{key}")


class Tap(Fill):
    def layout(self, case, settings, d_max, density, apparatus, finest):
        return bed_layout(case, settings, d_max, density, taps=int(settings.taps), apparatus=apparatus, finest=finest)

    def stages(self, protocol):
        return ["fill"] + [f"tap{i}" for i in range(1, int(protocol["taps"]) + 1)]

    def stage_caps(self, protocol, max_chunks, chunk_time):
        tap = min(int(max_chunks), max(2, math.ceil(float(protocol["tap_settle_cap_s"]) / chunk_time)))
        return [int(max_chunks)] + [tap] * int(protocol["taps"])

    def expected_stages(self, protocol):
        return self.stages(protocol)[:1 + min(int(protocol["taps"]), EXPECTED_TAPS)]

    def stages_measured(self, protocol):
        # the pour and the dumped taps are read; a tap between them that has not come to rest by its
        # cap is tapped again as it is, as the lab's tapper (a few taps a second) never waits for
        # rest. Measured on the paper case's adhesive 4:4 bed (adhesion_eepa 2.2e-3 J/m2): 59 of
        # 60 taps settled in their cap, tap 58 came near rest, then a collapse in the bed kept it
        # moving to the cap; taps 59 and 60 settled
        return ["fill"] + [f"tap{t}" for t in protocol["dump_taps"]]

    def check_meta(self, meta, file):
        super().check_meta(meta, file)
        p = meta["protocol"]
        taps = int(meta_number(p, "taps", 1, MAX_TAPS, True, file=file, field="protocol"))
        meta_number(p, "plateau_window", 2, 1000, True, file=file, field="protocol")
        meta_number(p, "plateau_change", 0, 1, False, file=file, field="protocol")
        meta_number(p, "tap_settle_cap_s", 1e-6, 1e3, False, file=file, field="protocol")
        check_taps_list(p, "dump_taps", taps, file, empty=False)
        check_taps_list(p, "check_taps", taps, file, empty=True)
        if p["dump_taps"][-1] != taps or any(t % p["plateau_window"] or t // p["plateau_window"] < MIN_WINDOWS
                                             for t in p["check_taps"]) or not set(p["check_taps"]) <= set(p["dump_taps"]):
            raise InputError("the taps dumped and tested do not follow packcli's schedule", file=file, field="protocol")

    def read_results(self, folder, meta):
        return read_tap(folder, meta)

    def within_run_se(self, result):
        out = bed_within_run_se(result)
        # the plateau is the last tapped bed carried on by the fitted compaction law: it keeps that
        # bed's sampling error (its spread over quadrant columns) and adds the fit's, in
        # quadrature. The fit's alone is no error of the bed: measured on the paper case's 0:8 bed
        # (4 seeds), fit SEs of 0.001 against an SD over seeds of 0.017; its columns' SE,
        # 0.007-0.010, is within 2x of that (docs/results/paper-l-bed-seeds.csv)
        fit, last = result.get("tap_pf_se"), result.get("tap_pf_last_sem")
        if fit is not None and math.isfinite(fit):
            out["tap_pf"] = math.hypot(fit, last) if last is not None and math.isfinite(last) else fit
        else:
            out["tap_pf"] = last
        out["tap_pf_last"] = result.get("tap_pf_last_sem")
        out["tap_core_pf"] = result.get("tap_core_pf_sem")
        out["hausner_ratio"] = result.get("hausner_ratio_se")  # from the columns' own ratios
        return out


TAP = Tap(name="tap", template="tap_settling.lmp.j2", observables=("bulk_pf", "tap_pf"),
          result_columns=("bulk_pf", "bulk_core_pf", "tap_pf", "tap_pf_last", "tap_core_pf", "hausner_ratio",
                          "carr_index", "taps", "plateau_reached", "segregation", "crystalline"),
          geometry_keys=BED_GEOMETRY)
