"""Every bed run says whether it is converged (benchmarks/convergence.py): its cell's width and
what its size classes leave out; the resolutions are defined from it."""

import dataclasses

import pytest

from conftest import DEM_CASE, PAPER_CASE
from packcli.case.dem_table import RESOLUTIONS
from packcli.case.loader import load_case
from packcli.dem.experiments.fill import CLASS_SENSITIVITY, CONVERGED_PF, PERIODIC_WIDTH, bed_convergence
from packcli.dem.setup import build_setup


def periodic(width, unit=1e-3):
    return {"container": "periodic", "container_diameter_m": width * unit, "apparatus_length_m": unit}


def test_width_and_classes_are_judged_apart():
    assert bed_convergence(periodic(PERIODIC_WIDTH), 0.0)["converged"]
    narrow = bed_convergence(periodic(PERIODIC_WIDTH - 2), 0.0)
    assert not narrow["width_converged"] and narrow["classes_converged"] and not narrow["converged"]
    assert "not converged" in narrow["note"] and f"from {PERIODIC_WIDTH:g}" in narrow["note"]
    # classes that lose 2 points of RCP leave the bed ~CLASS_SENSITIVITY x 2 points short
    short = bed_convergence(periodic(8), 0.02)
    assert short["width_converged"] and not short["classes_converged"]
    assert short["class_shortfall"] == pytest.approx(CLASS_SENSITIVITY * 0.02)
    just = bed_convergence(periodic(8), 0.999 * CONVERGED_PF / CLASS_SENSITIVITY)
    assert just["converged"]
    walled = bed_convergence({"container": "cylinder", "container_diameter_m": 0.1, "apparatus_length_m": 1e-3}, 0.0)
    assert not walled["width_converged"] and "walled cylinder" in walled["note"]


def test_the_paper_case_runs_say_how_far_they_are_from_converged():
    case = load_case(PAPER_CASE)
    quick = build_setup(case, "5:3", "tap", resolution="quick")
    default = build_setup(case, "5:3", "tap", resolution="default")
    assert not quick.convergence["width_converged"] and default.convergence["width_converged"]
    # more classes leave less out, and the shortfall is the one the run's class report prices
    assert default.convergence["class_shortfall"] < quick.convergence["class_shortfall"]
    cost = quick.class_rcp["rcp_psd"] - quick.class_rcp["rcp_classes"]
    assert quick.convergence["class_shortfall"] == pytest.approx(CLASS_SENSITIVITY * cost, abs=1e-6)
    assert any("not converged" in line for line in quick.scaling_lines())
    # what the benchmark covers is beds: a heap states nothing about it
    assert build_setup(case, "0:8", "repose", resolution="quick").convergence is None


def test_one_size_powders_lose_nothing_to_their_classes():
    case = load_case(DEM_CASE)  # two monodisperse powders
    s = dataclasses.replace(case.dem, container="periodic", container_diameters=PERIODIC_WIDTH)
    c = build_setup(case, "1:1", "fill", resolution="quick", settings=s).convergence
    assert c["class_shortfall"] == pytest.approx(0.0, abs=1e-3) and c["converged"]


def test_default_and_fine_are_converged_in_width_quick_is_not():
    assert RESOLUTIONS["quick"].container_diameters < PERIODIC_WIDTH
    assert RESOLUTIONS["default"].container_diameters >= PERIODIC_WIDTH
    assert RESOLUTIONS["fine"].container_diameters >= PERIODIC_WIDTH
    assert (RESOLUTIONS["quick"].classes_per_powder < RESOLUTIONS["default"].classes_per_powder
            < RESOLUTIONS["fine"].classes_per_powder)


def test_a_sweep_plan_says_it_is_not_converged(runner, tmp_path, monkeypatch):
    from packcli.cli import main

    monkeypatch.setenv("PACKCLI_LIGGGHTS", str(tmp_path / "no-liggghts"))  # counting needs no binary
    res = runner.invoke(main, ["sweep", str(PAPER_CASE), "--experiments", "fill,repose", "--resolution", "quick",
                               "--dry-run"])
    assert res.exit_code == 0, res.output
    line = next(x for x in res.output.splitlines() if x.startswith("not converged"))
    # the nine fills are beds (the two heaps are not covered), every one narrower than converged
    assert "9 of 9 bed runs" in line and "9 in a cell narrower" in line and "points of packing out" in line
