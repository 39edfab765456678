#!/usr/bin/env python3
"""Where a tap run's runaway energy comes from: the recorded deck of a run that gained energy,
replayed to the tap before it began (LIGGGHTS is deterministic on one rank: the replay's pour and
taps print the recorded run's lines) and changed from there on in one thing at a time:

* ``as_run``       the deck as it ran (a per-chunk dump of velocities, forces and spins is added);
* ``half_dt``      half the time step (the tap's impulse kept: the one-step gravity of a clump's
                   tap raised to v / (dt/2));
* ``no_rolling``   coefficientRollingFriction 0 on every pair (epsd2's torque capped at zero);
* ``no_adhesion``  EEPA's surfaceEnergy 0 (the plastic history of every contact kept).

Properties are changed by defining their fix property/global again (LIGGGHTS replaces a fix of
the same id and style); the contact histories carry on. Each variant runs ``--taps`` taps past
``--from-tap`` and stops. The table, the recorded run's own rows first: the kinetic energy at the
end of each of those taps, whether the tap came to rest, and its largest value over the energy
budget (packcli.dem.energy_budget). One LIGGGHTS process per variant, ``--jobs`` at a time; the replay to
the 55th tap of the paper case's 1:7 bed of 3g rods with adhesion takes ~28 min of one core.

    python benchmarks/runaway_variants.py RUN_FOLDER --out DIR [--from-tap 55] [--taps 2]
        [--variants as_run,half_dt,no_rolling,no_adhesion] [--jobs 2] [--table-only] [--csv FILE]
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from packcli.dem.energy_budget import energy_budget_of_meta
from packcli.dem.runner import chunk_energies, stage_ends

VARIANTS = ("as_run", "half_dt", "no_rolling", "no_adhesion")


def _zeroed(line: str) -> str:
    """A per-type-pair fix property/global line with every value 0 (its column count kept)."""
    words = line.split()
    return " ".join(words[:7] + ["0"] * (len(words) - 7))


def variant_deck(deck: str, variant: str, from_tap: int, taps: int) -> str:
    lines = deck.splitlines()
    dt = float(next(x for x in lines if x.startswith("timestep ")).split()[1])
    out, changed = [], False
    for line in lines:
        if changed and variant == "half_dt" and line.startswith("variable gravity equal ") and line.split()[-1] != "9.81":
            # the clump tap's one step of raised gravity: the same impulse at half the step
            g = float(line.split()[-1])
            line = f"variable gravity equal {9.81 + (g - 9.81) * 2:.10g}"
        out.append(line)
        if line.strip() == f"variable n_tap{from_tap} delete":
            changed = True
            if variant == "as_run":
                out.append("dump dv all custom {} vel.dump id type x y z vx vy vz fx fy fz omegax omegay omegaz radius"
                           .format(_chunk_steps(lines)))
                out.append('dump_modify dv format "%d %d' + " %.9g" * 13 + '"')
            elif variant == "half_dt":
                out.append(f"timestep {dt / 2:.10g}")
            elif variant == "no_rolling":
                out.append(_zeroed(next(x for x in lines if x.startswith("fix m_roll "))))
            elif variant == "no_adhesion":
                out.append(_zeroed(next(x for x in lines if x.startswith("fix m_eepa_g "))))
        if line.strip() == f"variable n_tap{from_tap + taps} delete":
            out.append('print "PACKCLI done"')
            break
    if not changed:
        raise SystemExit(f"the deck has no tap {from_tap}")
    return "\n".join(out) + "\n"


def _chunk_steps(lines) -> int:
    return int(next(x for x in lines if x.startswith("run ") and x.split()[1] != "1").split()[1])


def run(folder: Path):
    with open(folder / "stdout.txt", "wb") as out:
        subprocess.run(["liggghts", "-in", "in.deck", "-log", "log.liggghts"], cwd=folder, stdout=out,
                       stderr=subprocess.STDOUT, check=False)


def table(out: Path, run_folder: Path, meta: dict, variants, from_tap: int, taps: int):
    """One row per variant and tap (the recorded run's own first): how the tap ended (settled,
    not_settled at its cap, or stopped: the replay was stopped within it) and the kinetic energy
    then (a stopped tap's at its last chunk), and the tap's largest kinetic energy over the
    budget."""
    budget = energy_budget_of_meta(meta)
    rows = []
    sources = [("recorded", run_folder)] + [(v, out / v) for v in variants]
    for name, folder in sources:
        text = (folder / "stdout.txt").read_text(errors="replace")
        ends = stage_ends(text)
        chunks = chunk_energies(text)
        for i in range(from_tap, from_tap + taps + 1):
            stage = f"tap{i}"
            mine = [ke for st, _, ke in chunks if st == stage]
            state, ke = ends.get(stage, ("stopped" if mine else "not run", mine[-1] if mine else float("nan")))
            over = max((k / budget.limit(stage) for k in mine), default=float("nan"))
            rows.append({"variant": name, "tap": i, "end": state, "kinetic_energy_j": f"{ke:.3g}",
                         "chunks": len(mine), "max_over_budget": f"{over:.3g}"})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_folder", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--from-tap", type=int, default=55)
    ap.add_argument("--taps", type=int, default=2)
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--table-only", action="store_true", help="only read the variants' folders under --out")
    ap.add_argument("--csv", type=Path)
    a = ap.parse_args(argv)
    variants = [v for v in a.variants.split(",") if v]
    unknown = set(variants) - set(VARIANTS)
    if unknown:
        ap.error(f"unknown variants: {', '.join(sorted(unknown))}")
    meta = json.loads((a.run_folder / "meta.json").read_text())
    if not a.table_only:
        deck = (a.run_folder / "in.deck").read_text()
        for v in variants:
            (a.out / v).mkdir(parents=True, exist_ok=True)
            (a.out / v / "in.deck").write_text(variant_deck(deck, v, a.from_tap, a.taps))
        with ThreadPoolExecutor(a.jobs) as pool:
            list(pool.map(run, [a.out / v for v in variants]))
    rows = table(a.out, a.run_folder, meta, variants, a.from_tap, a.taps)
    w = csv.DictWriter(sys.stdout, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
