"""The kinetic energy a run can physically have (packcli.dem.energy_budget), on a real run that
gained energy: the paper case's 1:7 bed of 3g rods with EEPA adhesion 2.5e-3 J/m2 (session 34,
docs/results/paper-3g-adhesion-beds.csv). tests/data/runaway_tap holds its meta.json and, in
packcli_lines.txt, the PACKCLI lines of its stdout: every chunk of the pour and of taps 55-56, and
every stage's end up to tap 56."""

import json
from pathlib import Path

import pytest

from packcli.constants import GRAVITY
from packcli.dem.energy_budget import EnergyBudget, energy_budget_of_meta
from packcli.dem.runner import classify, stage_ends

DATA = Path(__file__).parent / "data" / "runaway_tap"


def test_the_recorded_runaway_bed_is_exploded_in_its_56th_tap_and_not_before():
    meta = json.loads((DATA / "meta.json").read_text())
    stdout = (DATA / "packcli_lines.txt").read_text()
    budget = energy_budget_of_meta(meta)
    status, failure, message = classify(stdout + "PACKCLI done\n", 0, budget)
    assert (status, failure) == ("failed", "exploded")
    assert "stage tap56" in message and "56 taps" in message
    # the pour and taps 1-55 ended at 4e-13 to 1e-11 J (tap 2 at its cap, the rest settled): far inside
    ends = stage_ends(stdout)
    assert len(ends) == 57 and all(ke < 1e-6 * budget.limit(stage) for stage, (_, ke) in ends.items()
                                   if stage != "tap56")
    # a tap gives the bed 1/2 M v^2 at its impact speed: the per-tap term is that, for the bed's mass
    v = meta["protocol"]["tap_impact_velocity"]
    m = meta["geometry"]["solid_mass_kg"]
    assert budget.per_tap_j == pytest.approx(0.5 * m * v * v, rel=0.05)
    # and the pour's term the bed's mass falling from the top of the insertion region to the box's bottom
    g = meta["geometry"]
    assert budget.poured_j == pytest.approx(m * GRAVITY * (g["insert_z_hi_m"] - g["box_z_lo_m"]), rel=0.05)


def test_a_stage_that_is_not_a_tap_has_the_pours_budget_only():
    b = EnergyBudget(1.0, 0.1)
    assert b.limit("fill") == b.limit("heap") == b.limit("tapx") == 1.0
    assert b.limit("tap10") == pytest.approx(2.0)
    assert b.excess("tap10", 1.9) is None and b.excess("fill", 1.1).startswith("kinetic energy 1.1 J in stage fill")
    assert b.excess("fill", float("nan")) is None  # NaN is the chunk check's (it names the text LIGGGHTS printed)
