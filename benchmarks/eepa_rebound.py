#!/usr/bin/env python3
"""What an EEPA impact gives back in LIGGGHTS 3.8: one sphere hits a wall head-on (no gravity),
and the rebound speed over the impact speed is printed for the deck's coefficientRestitution,
with the plasticity off (the viscous part alone) and with the plasticity packcli derives from the
case's restitution; Hertz at the case's restitution beside it. LIGGGHTS sizes edinburgh's damping
with k1 (N/m^1.5) as if it were a linear stiffness (normal_model_edinburgh.h), so the value a deck
writes is not the rebound its damping gives, and that rebound depends on the sphere and the speed
(docs/effects.md, README step 3j). Beside it, the damping of a resting contact: EEPA's over
Hertz's from LIGGGHTS' two formulas for two such spheres pressed by one's weight, and measured
for the sphere resting on the wall (its nudged oscillation's decay rate, gamma / 2m, over the
Hertz one's; the formulas give the wall's ratio too, which tests/test_eepa.py holds them to).
Seconds in all.

    python benchmarks/eepa_rebound.py [--restitution 0.5] [--written 0.95,0.99,0.999]
        [--diameters 1.9e-4,1.5e-3] [--speeds 0.04,0.2,1.0] [--csv FILE]

The diameters are deck spheres (the paper case's S D50 and its coarse L at size_scale 10); 0.04
m/s is a tap's drop (a stroke of ~0.1 mm), 1 m/s a pour's fall.
"""

from __future__ import annotations

import argparse
import math
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from packcli.dem.profile import Profile  # noqa: E402
from packcli.effects.adhesion_eepa import (VISCOUS_RESTITUTION, contact_constants,  # noqa: E402
                                           damping_over_hertz_at_rest, plasticity_ratio_for, resting_overlap)
from tables import print_and_write  # noqa: E402

# one sphere, one wall, the paper case's reduced modulus, Poisson ratio and density; {e} the deck's
# coefficientRestitution, {k2} the unloading stiffness factor 1 / (1 - plasticity ratio)
MODULUS, POISSON, DENSITY = 5e6, 0.3, 6280.0
CONTACT = """atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
region domain block -0.01 0.01 -0.01 0.01 -0.001 0.01 units box
create_box 1 domain
neighbor 0.0001 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {modulus}
fix m2 all property/global poissonsRatio peratomtype {poisson}
fix m3 all property/global coefficientRestitution peratomtypepair 1 {e}
fix m4 all property/global coefficientFriction peratomtypepair 1 0.5
fix e1 all property/global coefficientAdhesionStiffness peratomtypepair 1 0
fix e2 all property/global UnloadingStiffness peratomtypepair 1 {k2}
fix e3 all property/global pullOffForce peratomtypepair 1 0
fix e4 all property/global surfaceEnergy peratomtypepair 1 0
fix e5 all property/global adhesionExponent scalar 1.5
fix e6 all property/global overlapExponent scalar 1.5
pair_style gran model {model} tangential history
pair_coeff * *
fix floor all wall/gran model {model} tangential history primitive type 1 zplane 0.0
create_atoms 1 single 0 0 {z} units box
set atom 1 diameter {d} density {density}
"""
# a head-on impact, no gravity; {v0} the impact speed
COLLISION = CONTACT + """velocity all set 0 0 -{v0} units box
timestep 1e-7
fix integr all nve/sphere
variable vz equal vz[1]
thermo_style custom step v_vz
thermo 1000
run {steps}
"""
# the sphere resting on the wall under its weight, started at the resting overlap moving down at {v0}
RESTING = CONTACT + """velocity all set 0 0 -{v0} units box
timestep {dt}
fix integr all nve/sphere
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
variable vz equal vz[1]
variable z equal z[1]
thermo_style custom step v_vz v_z
thermo_modify format float %.15g
thermo {every}
run {steps}
"""


def rebound(workdir, *, plasticity: float, v0: float, written: float = 0.99999, diameter: float = 0.001,
            model: str = "edinburgh") -> float:
    """Rebound speed over impact speed of one sphere hitting a wall head-on. ``model = "hertz"``
    runs the Hertz contact with the same coefficientRestitution (the edinburgh properties unused)."""
    gap = 0.1 * diameter  # the sphere starts this far above the wall; the 1e-7 s steps cover its fall twice
    deck = COLLISION.format(modulus=MODULUS, poisson=POISSON, density=DENSITY, k2=1.0 / (1.0 - plasticity), v0=v0,
                            e=written, d=diameter, z=0.5 * diameter + gap, steps=20000 + int(2 * gap / v0 / 1e-7),
                            model=model)
    vz = [float(x) for x in re.findall(r"^\s+\d+\s+(\S+)\s*$", _run(workdir, deck), re.M)]
    if not vz or abs(vz[0] + v0) > 1e-6 * v0 or vz[-1] <= 0:
        raise RuntimeError(f"the sphere did not hit the wall and rebound (vz {vz[:1]} ... {vz[-1:]})")
    return vz[-1] / v0


def _run(workdir, deck: str) -> str:
    path = Path(workdir)
    (path / "in.deck").write_text(deck)
    return subprocess.run([Profile.from_env().binary(), "-in", "in.deck", "-echo", "none", "-log", "none"], cwd=path,
                          capture_output=True, text=True, timeout=120).stdout


def resting_decay(workdir, *, written: float, diameter: float, model: str = "edinburgh") -> dict:
    """One sphere resting on the wall under its weight (no plasticity, no adhesion), nudged: the
    decay rate of its small oscillation about the resting overlap, gamma / (2 m) whatever the
    stiffness, and that overlap, measured. ``model = "hertz"`` with ``written`` its restitution."""
    m_eff, k1 = contact_constants(diameter / 2, DENSITY, MODULUS, POISSON, on_wall=True)
    overlap = resting_overlap(k1, m_eff * 9.81)  # on a wall m_eff is the sphere's mass: its weight
    omega = math.sqrt(1.5 * k1 * math.sqrt(overlap) / m_eff)  # the contact's stiffness at rest
    period = 2 * math.pi / omega
    dt = period / 2000
    every = 20  # 100 samples a period
    v0 = 0.05 * overlap * omega  # an oscillation 5 % of the overlap: the damping at rest, not on the way down
    deck = RESTING.format(modulus=MODULUS, poisson=POISSON, density=DENSITY, k2=1.0, v0=v0, e=written, d=diameter,
                          z=diameter / 2 - overlap, dt=f"{dt:.6g}", every=every, steps=8 * 2000, model=model)
    rows = re.findall(r"^\s+(\d+)\s+(\S+)\s+(\S+)\s*$", _run(workdir, deck), re.M)
    step, vz, z = (np.array([float(r[i]) for r in rows]) for i in range(3))
    if len(vz) < 400 or abs(vz[0] + v0) > 1e-6 * v0:
        raise RuntimeError(f"no oscillation printed ({len(vz)} samples)")
    # the extremes of the velocity, each refined by a parabola through it and its neighbours
    i = np.flatnonzero((np.abs(vz[1:-1]) >= np.abs(vz[:-2])) & (np.abs(vz[1:-1]) > np.abs(vz[2:]))) + 1
    a, b, c = np.abs(vz[i - 1]), np.abs(vz[i]), np.abs(vz[i + 1])
    shift = 0.5 * (a - c) / (a - 2 * b + c)
    peaks, times = b - 0.25 * (a - c) * shift, (step[i] + shift * every) * dt
    keep = peaks > 1e-3 * v0  # above the print's resolution
    if keep.sum() < 4:
        raise RuntimeError(f"the oscillation died within {keep.sum()} half periods")
    rate = -np.polyfit(times[keep], np.log(peaks[keep]), 1)[0]
    return {"decay_rate": rate, "overlap": diameter / 2 - z[-1], "m_eff": m_eff, "k1": k1,
            "expected_overlap": overlap}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--restitution", type=float, default=0.5, help="the case's restitution (the paper case's, ASSUMED)")
    ap.add_argument("--written", default="0.95,0.99,0.999",
                    help="deck coefficientRestitution values under EEPA (packcli writes %g)" % VISCOUS_RESTITUTION)
    ap.add_argument("--diameters", default="1.9e-4,1.5e-3", help="deck sphere diameters, m")
    ap.add_argument("--speeds", default="0.04,0.2,1.0", help="impact speeds, m/s")
    ap.add_argument("--csv", help="write the table here")
    args = ap.parse_args()
    if not 0.0 < args.restitution < 1.0:
        ap.error("--restitution: must be in (0, 1)")
    try:
        written = [float(x) for x in args.written.split(",")]
        diameters = [float(x) for x in args.diameters.split(",")]
        speeds = [float(x) for x in args.speeds.split(",")]
    except ValueError as exc:
        ap.error(f"comma-separated numbers: {exc}")
    if not all(0.0 < w < 1.0 for w in written) or min(diameters) <= 0 or min(speeds) <= 0:
        ap.error("--written in (0, 1), --diameters and --speeds > 0")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for d in diameters:
            at_rest = {}
            hertz_rate = resting_decay(tmp, written=args.restitution, diameter=d, model="hertz")["decay_rate"]
            for w in written:
                # two such spheres at rest, one's weight on the other: EEPA's damping over Hertz's
                at_rest[f"eepa_{w:g}_damping_over_hertz_at_rest"] = damping_over_hertz_at_rest(
                    w, args.restitution, d / 2, DENSITY, MODULUS, POISSON)
                # and measured: the sphere resting on the wall, its oscillation's decay over Hertz's
                try:
                    eepa_rate = resting_decay(tmp, written=w, diameter=d)["decay_rate"]
                except RuntimeError:  # damped out within four half periods: no rate to fit
                    eepa_rate = float("nan")
                at_rest[f"eepa_{w:g}_on_wall_decay_over_hertz"] = eepa_rate / hertz_rate
            for v0 in speeds:
                row = {"diameter_mm": d * 1e3, "speed_m_s": v0,
                       f"hertz_{args.restitution:g}": rebound(tmp, plasticity=0.0, v0=v0, written=args.restitution,
                                                             diameter=d, model="hertz")}
                for w in written:
                    lam = plasticity_ratio_for(args.restitution, viscous_restitution=w)
                    row[f"eepa_{w:g}_viscous_only"] = rebound(tmp, plasticity=0.0, v0=v0, written=w, diameter=d)
                    row[f"eepa_{w:g}_with_plasticity_{lam:.3f}"] = rebound(tmp, plasticity=lam, v0=v0, written=w,
                                                                          diameter=d)
                    row[f"eepa_{w:g}_damping_over_hertz_at_rest"] = at_rest[f"eepa_{w:g}_damping_over_hertz_at_rest"]
                    row[f"eepa_{w:g}_on_wall_decay_over_hertz"] = at_rest[f"eepa_{w:g}_on_wall_decay_over_hertz"]
                rows.append(row)
    print_and_write(pd.DataFrame(rows), args.csv, "{:.3f}",
                    f"rebound / impact speed, one sphere on a wall (LIGGGHTS {Profile.from_env().version()}); "
                    f"the case's restitution {args.restitution:g}")


if __name__ == "__main__":
    main()
